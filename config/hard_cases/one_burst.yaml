# Hard case 2c, many particles with one ejection time: a single burst of 150 bombs (T_l = 0 gives one
# burst at t = 0), ejection points spread by only 2 m, so the burst is crowded from its first instant:
# overlaps at ejection (pass-through policy), near-simultaneous contacts, chains. Audited (N = 150).
name: hard-one-burst
seed: 11
collisions: {enabled: true, restitution: 0.5, elastic_below: 1.0e-3}
vent: {rotation_deg: 0.0, offset_sigma: 2.0}
bursts:
  interval: {mean: 0.1, sigma: 0.0}
  last_burst_time: 0.0
  particles_per_burst: {mean: 150, sigma: 0.0}
particles:
  density: {mean: 1450.0, sigma: 500.0}
  diameter: {mean: 0.5, sigma: 0.3}
  speed: {mean: 40.0, sigma: 10.0}
  inclination_sigma_deg: 10.0
