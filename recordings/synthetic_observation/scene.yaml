name: synthetic-observation
seed: 2024
gravity: 9.81
ground: {z: 0.0}
collisions: {enabled: true, restitution: 0.8, elastic_below: 0.001}
vent: {rotation_deg: 0.0, offset_sigma: 6.0}
bursts:
  interval: {mean: 0.25, sigma: 0.0}
  last_burst_time: 2.0
  particles_per_burst: {mean: 12.0, sigma: 0.0}
particles:
  density: {mean: 1450.0, sigma: 500.0}
  diameter: {mean: 0.7, sigma: 0.25}
  speed: {mean: 32.0, sigma: 7.0}
  inclination_sigma_deg: 8.0
limits: {max_events: 0}
camera:
  position: [0.0, -450.0, 100.0]
  look_at: [0.0, 0.0, 70.0]
  up: [0.0, 0.0, 1.0]
  camera_info:
    image_width: 320
    image_height: 240
    camera_name: flir_640x480_roi
    camera_matrix:
      rows: 3
      cols: 3
      data: [1443.4, 0.0, 159.5, 0.0, 1443.4, -0.5, 0.0, 0.0, 1.0]
    distortion_model: plumb_bob
    distortion_coefficients:
      rows: 1
      cols: 5
      data: [0.0, 0.0, 0.0, 0.0, 0.0]
    rectification_matrix:
      rows: 3
      cols: 3
      data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    projection_matrix:
      rows: 3
      cols: 4
      data: [1443.4, 0.0, 159.5, 0.0, 0.0, 1443.4, -0.5, 0.0, 0.0, 0.0, 1.0, 0.0]
  frame_rate: 30.0
  background_temperature: 285.0
  sensor:
    encoding: 16UC1
    kelvin_per_count: 0.04
    netd: 0.08
    band_um: [7.5, 14.0]
  bomb_temperature: {model: cooling, initial: 1300.0, time_constant: 60.0, emissivity: 0.95}
