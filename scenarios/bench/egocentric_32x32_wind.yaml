# Benchmark scenario (farmcover benchmark env): 32×32 inline field, 4 drones, wind-driven shadows,
# egocentric observations. Guidance is off so the number measures the environment, not the planner.
name: bench_egocentric_32x32_wind
description: Environment benchmark, 32×32 cells, 4 UAVs, wind clouds, egocentric observations.
field:
  grid: {rows: 32, cols: 32}
cell:
  size_m: 10
fleet:
  count: 4
  speed_mps: 10
clouds:
  model: wind
  wind_speed_mps: 10
  wind_from_deg: 270
  shadow_fraction: 0.2
observation:
  preset: egocentric
  window: 11
  overview: 11
  guidance: false
