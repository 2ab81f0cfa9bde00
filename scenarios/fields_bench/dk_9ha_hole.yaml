# Real-field benchmark (farmcover benchmark fields): Danish IACS parcel, feature 4 (9.3 ha, 1 hole; Danish Agricultural Agency, CC0-1.0).
# The file is read from ../shared/data (see its MANIFEST.md for source and licence); it is not copied.
# Cell size from a 20 MP 1-inch camera (13.2 mm sensor, 8.8 mm lens, 5472 px) at 60 m, side overlap 0.8.
# The benchmark plays this scenario with 2 and 4 drones and with wind and stochastic shadows.
name: dk_9ha_hole
description: Danish IACS parcel, feature 4 (9.3 ha, 1 hole; Danish Agricultural Agency, CC0-1.0).
field:
  path: ../../../shared/data/fields/shapefile/dk-marker-2026-utm32/Marker_2026.shp
  feature: 4
cell:
  camera: {altitude_m: 60, sensor_width_mm: 13.2, focal_length_mm: 8.8, image_width_px: 5472, side_overlap: 0.8}
fleet:
  count: 2
  speed_mps: 8
clouds:
  model: wind
  wind_speed_mps: 8
  wind_from_deg: 270
  shadow_fraction: 0.15
observation:
  preset: egocentric
