# Hard case 7, scale extremes in one scene: D = 1 mm and D = 20 m, speeds 0.1 ... 600 m/s, bombs with
# zero vertical speed (exactly 0 and -0, on and above the ground). Groups are far apart except where a
# collision is intended. C_R = 0.5.
name: hard-scale-extremes
collisions: {enabled: true, restitution: 0.5, elastic_below: 1.0e-3}
particles:
  explicit:
    # a 20 m block rising at 30 m/s, hit side-on by a 1 mm grain at 300 m/s (mass ratio ~1e-13)
    - {t: 0.0, position: [0.0, 0.0, 0.0], velocity: [0.0, 0.0, 30.0], diameter: 20.0, density: 2500.0}
    - {t: 0.0, position: [-200.0, 0.0, 5.0], velocity: [300.0, 0.0, 30.0], diameter: 0.001, density: 2500.0}
    # a 20 m block rising at 50 m/s, hit on top by a 1 mm grain falling at 550 m/s (600 m/s closing)
    - {t: 0.0, position: [2000.0, 0.0, 0.0], velocity: [0.0, 0.0, 50.0], diameter: 20.0, density: 2500.0}
    - {t: 0.0, position: [2000.0, 0.0, 200.0], velocity: [0.0, 0.0, -550.0], diameter: 0.001, density: 2500.0}
    # a 1 mm grain straight up at 600 m/s (122 s of flight, 18 km high), alone
    - {t: 0.0, position: [4000.0, 0.0, 0.0], velocity: [0.0, 0.0, 600.0], diameter: 0.001, density: 2500.0}
    # 0.1 m/s: a 0.02 s hop
    - {t: 0.0, position: [5000.0, 0.0, 0.0], velocity: [0.0, 0.0, 0.1], diameter: 0.5, density: 2500.0}
    # zero vertical speed on the ground (exactly 0, and -0): ejected and deposited at the same instant
    - {t: 0.0, position: [6000.0, 0.0, 0.0], velocity: [10.0, 0.0, 0.0], diameter: 1.0, density: 2500.0}
    - {t: 0.0, position: [7000.0, 0.0, 0.0], velocity: [5.0, 0.0, -0.0], diameter: 1.0, density: 2500.0}
    # zero vertical speed 10 m up
    - {t: 0.0, position: [8000.0, 0.0, 10.0], velocity: [20.0, 0.0, 0.0], diameter: 1.0, density: 2500.0}
