# Hard case 8, chains: along one vertical line, a heavy bomb H (D = 1 m) rising at 60 m/s hits a light
# one L (D = 0.2 m, 1/125 of its mass) rising at 30 m/s; L sits 6e-11 m below a second heavy bomb M
# moving with it, so after H's hit L strikes M ~1e-12 s later, bounces back onto H, and so on: a chain
# of collisions within nanoseconds between the same pairs. Each repeat of H-L must follow an event of
# L (its hit on M): never a phantom repeat at t_c + 0 of a pair that just collided.
name: hard-chain
collisions: {enabled: true, restitution: 1.0, elastic_below: 1.0e-3}
particles:
  explicit:
    - {t: 0.0, position: [0.0, 0.0, 0.0], velocity: [0.0, 0.0, 60.0], diameter: 1.0, density: 2500.0}
    - {t: 0.0, position: [0.0, 0.0, 10.0], velocity: [0.0, 0.0, 30.0], diameter: 0.2, density: 2500.0}
    - {t: 0.0, position: [0.0, 0.0, 10.60000000006], velocity: [0.0, 0.0, 30.0], diameter: 1.0, density: 2500.0}
