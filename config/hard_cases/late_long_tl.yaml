# Hard case 6, late times: a long eruption, one burst every 2e4 s until T_l = 1e7 s (500 bursts of 4),
# so the engine clock itself reaches ~1e7 s, where a double resolves only ~1.9e-9 s. Landing points
# must still match the closed form to 1e-9 relative (the test also runs T_l = 1e5 s, interval 200 s).
# sigma_r = 1.5 m makes some bombs of a burst collide, at engine times up to 1e7 s.
name: hard-late-long-tl
seed: 21
collisions: {enabled: true, restitution: 0.5, elastic_below: 1.0e-3}
vent: {rotation_deg: 0.0, offset_sigma: 1.5}
bursts:
  interval: {mean: 2.0e4, sigma: 0.0}
  last_burst_time: 1.0e7
  particles_per_burst: {mean: 4, sigma: 0.0}
