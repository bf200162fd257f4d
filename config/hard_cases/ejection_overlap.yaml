# Hard case 3, overlap at ejection: sigma_r = 0 puts every bomb of a burst at the vent centre, all
# overlapping (distance 0 < R1 + R2 = 2 m). Policy (engine): a pair deeper than CONTACT_TOLERANCE
# (1e-9 of R1 + R2) at ejection has no contact root; it passes through until it has separated, and
# behaves as any other pair from then on. 3 bursts of 50, 2 s apart: later bursts meet earlier ones.
name: hard-ejection-overlap
seed: 5
collisions: {enabled: true, restitution: 0.5, elastic_below: 1.0e-3}
vent: {rotation_deg: 0.0, offset_sigma: 0.0}
bursts:
  interval: {mean: 2.0, sigma: 0.0}
  last_burst_time: 5.0
  particles_per_burst: {mean: 50, sigma: 0.0}
particles:
  density: {mean: 1450.0, sigma: 500.0}
  diameter: {mean: 2.0, sigma: 0.0}
  speed: {mean: 40.0, sigma: 10.0}
  inclination_sigma_deg: 5.0
