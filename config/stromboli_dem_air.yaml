# Table 2 on terrain and in air: stromboli_dem (the central crater of the synthetic Stromboli-like DEM,
# config/dem/stromboli_synthetic.tif, SYNTHETIC) with sphere drag in the ISA atmosphere. The atmosphere's
# vent level is the DEM's height at the vent (716 m above sea level: air.atmosphere.vent_altitude left
# out); bombs land on the crater's walls and terrace as on stromboli_dem, a little shorter. Every key not
# given is Table 2's or the default air's (docs/air.md).
name: stromboli-dem-air
seed: 1
ground:
  dem: dem/stromboli_synthetic.tif   # relative to this file
  vent: [518302.0, 4294698.0]        # easting, northing (m) in the DEM's CRS
  crs: "EPSG:32633"                  # UTM 33N, as the file says (may be left out)
air: {}
