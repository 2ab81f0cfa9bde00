# Real-field benchmark (farmcover benchmark fields): ISOXML field '25.77ha with holes' (isoxml-dotnet test data, Apache-2.0), 2 interior rings.
# The file is read from ../shared/data (see its MANIFEST.md for source and licence); it is not copied.
# Cell size from a 20 MP 1-inch camera (13.2 mm sensor, 8.8 mm lens, 5472 px) at 60 m, side overlap 0.75.
# The benchmark plays this scenario with 2 and 4 drones and with wind and stochastic shadows.
name: iso_25ha_holes
description: ISOXML field '25.77ha with holes' (isoxml-dotnet test data, Apache-2.0), 2 interior rings.
field:
  path: ../../../shared/data/fields/isoxml/isoxmldotnet-generated-with-holes/TASKDATA.XML
  feature: "25.77ha with holes"
cell:
  camera: {altitude_m: 60, sensor_width_mm: 13.2, focal_length_mm: 8.8, image_width_px: 5472, side_overlap: 0.75}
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
