# Hard case 7b: gamma = 90 deg and theta = 0 (sigma_theta = 0): every bomb leaves horizontally from the
# ground, with vz = v cos(90 deg) = 6e-17 v (the rounding of cos), so it lands ~1e-15 s later. Wide
# sizes and speeds (this seed draws D = 0.17 ... 24 m, v = 69 ... 776 m/s), many overlapping at ejection.
name: hard-horizontal-burst
seed: 4
collisions: {enabled: true, restitution: 0.5, elastic_below: 1.0e-3}
vent: {rotation_deg: 90.0, offset_sigma: 5.0}
bursts:
  interval: {mean: 0.5, sigma: 0.0}
  last_burst_time: 1.0
  particles_per_burst: {mean: 30, sigma: 0.0}
particles:
  density: {mean: 1450.0, sigma: 500.0}
  diameter: {mean: 5.0, sigma: 8.0}
  speed: {mean: 300.0, sigma: 250.0}
  inclination_sigma_deg: 0.0
