# Reference scene: Table 2 of Tsunematsu et al. (2014), with elastic collisions (C_R = 1).
# Every key is listed; any key left out of a scene file takes the value shown here.
name: stromboli-table2
seed: 1                      # random seed (numpy PCG64)
gravity: 9.81                # g (m/s^2)
ground: {z: 0.0}             # flat ground height (m)
collisions:
  enabled: true              # collisions on; false = independent ballistic flights
  restitution: 1.0           # C_R: 1 = elastic, 0 = perfectly inelastic
  elastic_below: 1.0e-3      # normal approach speeds below this (m/s) bounce elastically (collapse guard)
vent:
  rotation_deg: 0.0          # gamma: tilt of the ejection cone from vertical (deg), in [0, 90]
  offset_sigma: 10.0         # sigma_r: spread of ejection points x0, y0 around the vent centre (m)
bursts:
  interval: {mean: 0.1, sigma: 0.0}             # Delta t_b: mu, sigma (s)
  last_burst_time: 10.0                         # T_l (s); N_b = T_l / Delta t_b = 100 bursts
  particles_per_burst: {mean: 20, sigma: 0.0}   # N_p: mu, sigma; N = N_b * N_p = 2000
particles:
  density: {mean: 1450.0, sigma: 500.0}   # rho_p: mu, sigma (kg/m^3)
  diameter: {mean: 0.5, sigma: 0.3}       # D = 2R: mu, sigma (m)
  speed: {mean: 40.0, sigma: 10.0}        # v = |V_e|: mu, sigma (m/s)
  inclination_sigma_deg: 5.0              # sigma_theta: inclination from vertical ~ N(0, sigma_theta) (deg)
limits:
  max_events: 0              # 0 = the engine picks a bound; > 0 = hard cap, exceeding it is an error
