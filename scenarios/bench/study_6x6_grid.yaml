# Benchmark scenario (farmcover benchmark env): the source study's 6×6 grid, 2 drones, 3 grid obstacles,
# the study observation vector.
name: bench_study_6x6_grid
description: Environment benchmark, 6×6 cells, 2 UAVs, grid obstacles, study observations.
field:
  grid: {rows: 6, cols: 6}
cell:
  size_m: 10
fleet:
  count: 2
clouds:
  model: grid
  count: 3
  move_every: 2
observation:
  preset: study
episode:
  max_steps: 400
