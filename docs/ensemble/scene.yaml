name: stromboli-table2
seed: 1
gravity: 9.81
ground: {z: 0.0}
collisions: {enabled: true, restitution: 1.0, elastic_below: 0.001}
vent: {rotation_deg: 0.0, offset_sigma: 10.0}
bursts:
  interval: {mean: 0.1, sigma: 0.0}
  last_burst_time: 10.0
  particles_per_burst: {mean: 20.0, sigma: 0.0}
particles:
  density: {mean: 1450.0, sigma: 500.0}
  diameter: {mean: 0.5, sigma: 0.3}
  speed: {mean: 40.0, sigma: 10.0}
  inclination_sigma_deg: 5.0
limits: {max_events: 0}
