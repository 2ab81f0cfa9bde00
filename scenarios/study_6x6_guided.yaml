# The source study's 6×6 grid, one drone, guided obstacles.
# The study does not state its obstacle count; its static case (min 32 steps on 36 cells) implies K = 3.
name: study_6x6_guided
description: Source-study replication, 6×6 grid, one UAV, guided obstacles (K = 3 single-cell obstacles).
field:
  grid: {rows: 6, cols: 6}
cell:
  size_m: 10
fleet:
  count: 1
  start: [[0, 0]]
clouds:
  model: grid
  count: 3
  move_every: 2
rewards: {new_cell: 10, collision: -1, revisit: -0.1}
observation:
  preset: study_guided
episode:
  max_steps: 400
training:
  timesteps: 1000000
  quick_timesteps: 100000
  n_envs: 16
  net_arch: [64, 64]
  activation: tanh
