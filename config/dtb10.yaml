# Fig. 6 of Tsunematsu et al. (2014), the long-interval end: bursts every 10 s, longer than the
# ~8 s flight of a 40 m/s bomb, so inter-burst collisions (and the extra travel distance) vanish.
# Table 2 otherwise; T_l = 1000 s keeps 100 bursts (N = 2000) as in the reference case.
name: stromboli-dtb10
bursts:
  interval: {mean: 10.0, sigma: 0.0}   # Delta t_b (s)
  last_burst_time: 1000.0              # T_l (s)
