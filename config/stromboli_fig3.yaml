# Fig. 3 of Tsunematsu et al. (2014): Table 2 with the particle diameter fixed at 1 m (N = 2000).
# Only what differs from Table 2 is stated; sigma must be given too, or it keeps Table 2's 0.3.
name: stromboli-fig3
particles:
  diameter: {mean: 1.0, sigma: 0.0}   # D (m), fixed
