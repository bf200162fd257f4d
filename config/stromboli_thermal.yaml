# The Table 2 scene (Tsunematsu et al. 2014) seen by a FLIR-like thermal camera, placed as Stromboli
# observers place theirs: on the crater rim (Pizzo sopra la Fossa style), a few hundred metres from the
# vent and above it, looking at the jet. Every physics key takes its Table 2 value (see
# stromboli_table2.yaml); only the camera is added.
name: stromboli-thermal
camera:
  position: [0.0, -450.0, 100.0]   # 450 m south of the vent, 100 m above it (m, vent frame: x E, y N, z up)
  look_at: [0.0, 0.0, 70.0]        # the middle of the jet (bombs reach ~80 m at 40 m/s)
  up: [0.0, 0.0, 1.0]
  camera_info: cameras/flir_640x480.yaml   # 640 x 480, 25.0 deg x 18.9 deg; relative to this file
  frame_rate: 30.0                 # Hz, in sim time
  background_temperature: 290.0    # K: sky and cold flank behind the jet
  sensor:
    encoding: 16UC1                # counts = T / kelvin_per_count (offset 0 K)
    kelvin_per_count: 0.04         # radiometric cameras: 0.01-0.04 K/count; 0.04 spans 0-2621 K
    netd: 0.05                     # K, noise-equivalent temperature difference
    band_um: [7.5, 14.0]           # LWIR band of the in-band Planck radiance
  bomb_temperature:
    model: cooling                 # T = T_bg + (initial - T_bg) exp(-age / (time_constant * D / 1 m))
    initial: 1300.0                # K at ejection (basaltic magma at Stromboli ~1100-1150 C at the vent)
    time_constant: 60.0            # s for a 1 m bomb: a 0.5 m bomb cools 1300 -> ~1065 K in 8 s of flight
    emissivity: 0.95
