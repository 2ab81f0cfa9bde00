# Multi-drone version of the source study's moving-obstacle task: 6×6 grid, 2 drones, 3 single-cell
# obstacles doing a uniform random walk at half the drone speed (the study's density, 3 per 36 cells).
name: study_6x6_moving_2drones
description: 6×6 grid, 2 UAVs, 3 moving grid obstacles (study settings).
field:
  grid: {rows: 6, cols: 6}
cell:
  size_m: 10
fleet:
  count: 2
  start: [[0, 0], [5, 5]]
clouds:
  model: grid
  count: 3
  move_every: 2
rewards: {new_cell: 10, collision: -1, revisit: -0.1}
observation:
  preset: study
episode:
  max_steps: 400
