# Fig. 4 of Tsunematsu et al. (2014): a light bomb from an earlier burst, falling back, is hit from
# below by a heavy bomb from a later burst that is still rising.
#   paper: light 3 kg ejected at t1 = 0 with 56 m/s; heavy 81 kg ejected at t2 = 4.8 s with 68 m/s;
#          collision at t = 7.6 s; speeds just before 16.6 (light) and 41.1 m/s (heavy),
#          just after 72.2 and 38.7 m/s.
# The paper gives no directions or positions; these are derived here:
#   density 1450 kg/m^3 (Table 2 mean) -> D = (6 m / (pi rho))^(1/3) = 0.158095 m and 0.474285 m.
#   Both leave the vent centre (0, 0, 0) in the +x, z plane, inclined 10.818 deg (light) and
#   24.773 deg (heavy) from vertical, solved (g = 9.81) so that first contact happens at t = 7.6 s
#   exactly and is central: at 7.6 s the centre separation is R1 + R2 = 0.316190 m along the
#   relative velocity, at about (79.8, 0, 134.6) m.
#   Ours then gives, just before contact, 22.20 m/s (light: falling, v = (10.51, 0, -19.55))
#   and 44.57 m/s (heavy: rising, v = (28.49, 0, 34.27)); with C_R = 1 and a central hit, about 95.6
#   and 40.8 m/s just after. (With g = 9.81 a 56 m/s bomb cannot be slower than 18.6 m/s at 7.6 s,
#   so the paper's 16.6 m/s is out of reach; its smaller kick suggests an off-centre hit.)
#   These numbers come from the derivation, not from the engine: they are for the engine to confirm.
name: fig4-encounter
collisions: {enabled: true, restitution: 1.0}
particles:
  explicit:
    - {t: 0.0, position: [0.0, 0.0, 0.0], velocity: [10.510779, 0.0, 55.004759], diameter: 0.158095, density: 1450.0}
    - {t: 4.8, position: [0.0, 0.0, 0.0], velocity: [28.493475, 0.0, 61.742383], diameter: 0.474285, density: 1450.0}
