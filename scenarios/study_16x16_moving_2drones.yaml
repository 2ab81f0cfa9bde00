# Multi-drone version of the source study's moving-obstacle task: 16×16 grid, 2 drones, 21 single-cell
# obstacles doing a uniform random walk at half the drone speed (the study's density, 3 per 36 cells).
name: study_16x16_moving_2drones
description: 16×16 grid, 2 UAVs, 21 moving grid obstacles (study settings).
field:
  grid: {rows: 16, cols: 16}
cell:
  size_m: 10
fleet:
  count: 2
  start: [[0, 0], [15, 15]]
clouds:
  model: grid
  count: 21
  move_every: 2
# the study's information: each decision sees where the obstacles are now, nothing of where they go
forecast: {mode: none}
rewards: {new_cell: 10, collision: -1, revisit: -0.1}
observation:
  preset: study
episode:
  max_steps: 1200
