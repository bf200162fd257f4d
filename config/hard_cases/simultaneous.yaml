# Hard case 2, simultaneous events (one burst: every particle leaves at t = 0). g = 8 m/s^2 so that
# the times below are exact binary numbers. Groups are 100 m apart and never meet.
# Tie policy (engine): at one instant, bursts, then depositions, then collisions, then by particle ids;
# a contact at the very instant a partner lands is no collision (the deposition comes first).
name: hard-simultaneous
gravity: 8.0
collisions: {enabled: true, restitution: 1.0, elastic_below: 1.0e-3}
particles:
  explicit:
    # (a) ids 0-2: A and B strike C from opposite sides at exactly t = 1 s (exact binary arithmetic)
    - {t: 0.0, position: [-3.0, 0.0, 0.0], velocity: [2.0, 0.0, 20.0], diameter: 1.0, density: 1000.0}
    - {t: 0.0, position: [0.0, 0.0, 0.0], velocity: [0.0, 0.0, 20.0], diameter: 1.0, density: 1000.0}
    - {t: 0.0, position: [3.0, 0.0, 0.0], velocity: [-2.0, 0.0, 20.0], diameter: 1.0, density: 1000.0}
    # (b) ids 3-4: mirror pair dropped from z = 4 m (g = 8: lands at exactly t = 1 s) that touches at
    #     exactly t = 1 s, on the ground: the contact and the deposition are the same instant
    - {t: 0.0, position: [-1.5, 100.0, 4.0], velocity: [1.0, 0.0, 0.0], diameter: 1.0, density: 1000.0}
    - {t: 0.0, position: [1.5, 100.0, 4.0], velocity: [-1.0, 0.0, 0.0], diameter: 1.0, density: 1000.0}
    # (c) ids 5-11: a hexagon of 6 imploding onto a centre particle: at t = 2 s all 6 touch the centre
    #     and their 6 neighbours at once (12 contacts, equal to rounding)
    - {t: 0.0, position: [0.0, -100.0, 0.0], velocity: [0.0, 0.0, 20.0], diameter: 1.0, density: 1000.0}
    - {t: 0.0, position: [5.0, -100.0, 0.0], velocity: [-2.0, 0.0, 20.0], diameter: 1.0, density: 1000.0}
    - {t: 0.0, position: [2.5000000000000004, -95.6698729810778, 0.0], velocity: [-1.0000000000000002, -1.7320508075688772, 20.0], diameter: 1.0, density: 1000.0}
    - {t: 0.0, position: [-2.499999999999999, -95.6698729810778, 0.0], velocity: [0.9999999999999996, -1.7320508075688774, 20.0], diameter: 1.0, density: 1000.0}
    - {t: 0.0, position: [-5.0, -100.0, 0.0], velocity: [2.0, -2.4492935982947064e-16, 20.0], diameter: 1.0, density: 1000.0}
    - {t: 0.0, position: [-2.500000000000002, -104.3301270189222, 0.0], velocity: [1.0000000000000009, 1.7320508075688767, 20.0], diameter: 1.0, density: 1000.0}
    - {t: 0.0, position: [2.5000000000000004, -104.3301270189222, 0.0], velocity: [-1.0000000000000002, 1.7320508075688772, 20.0], diameter: 1.0, density: 1000.0}
