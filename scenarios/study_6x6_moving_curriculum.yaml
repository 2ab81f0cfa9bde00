# The source study's 6×6 grid, one drone, moving obstacles: egocentric images with frontier guidance, trained
# by PPO from scratch (no imitation) with potential-based shaping toward the guidance and a curriculum from
# a clear sky to the moving obstacles (the study's future work).
# The study does not state its obstacle count; its static case (min 32 steps on 36 cells) implies K = 3.
name: study_6x6_moving_curriculum
description: Source-study task, 6×6 grid, one UAV, moving obstacles (K = 3), egocentric, frontier guidance, curriculum.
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
# the study's information: each decision sees where the obstacles are now, nothing of where they go
forecast: {mode: none}
rewards: {new_cell: 10, collision: -1, revisit: -0.1, shaping_gamma: 0.97}
observation:
  preset: egocentric
  guidance_planner: frontier
episode:
  max_steps: 400
training:
  timesteps: 1000000
  quick_timesteps: 40960
  n_envs: 32
  seed: 0
  guidance_shaping: 1.0
  curriculum:
    - {name: clear, clouds: {model: none}, completion_threshold: 0.95, max_timesteps: 200000}
    - {name: moving, clouds: {model: grid, count: 3, move_every: 2}}
  ppo: {n_steps: 128, batch_size: 512, n_epochs: 4, learning_rate: 0.0003, ent_coef: 0.01, gae_lambda: 0.95, gamma: 0.97}
  eval_every: 100000
  eval_episodes: 50
  checkpoint_every: 100000
