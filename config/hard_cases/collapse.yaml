# Hard case 4, inelastic collapse: dense bursts of 200 bombs of D ~ 1.5 m from ejection points spread
# by only 1 m (sigma_r), perfectly inelastic (C_R = 0; the test also runs C_R = 0.1). Clusters that
# lose all normal relative speed at every contact would need infinitely many collisions in finite
# time. Guard (collisions.elastic_below, DynamO-style): a contact whose normal approach speed is below
# 1e-3 m/s is elastic; each such collision is counted (summary: elastic_guard_collisions).
# Run without audit (N = 400 is too many for its O(N^2) per event), with cheaper checks.
name: hard-collapse
seed: 3
collisions: {enabled: true, restitution: 0.0, elastic_below: 1.0e-3}
vent: {rotation_deg: 0.0, offset_sigma: 1.0}
bursts:
  interval: {mean: 1.0, sigma: 0.0}
  last_burst_time: 1.5
  particles_per_burst: {mean: 200, sigma: 0.0}
particles:
  density: {mean: 1450.0, sigma: 500.0}
  diameter: {mean: 1.5, sigma: 0.3}
  speed: {mean: 40.0, sigma: 10.0}
  inclination_sigma_deg: 5.0
