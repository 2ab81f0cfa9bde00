# The source study's 6×6 grid, one drone, moving obstacles, with farmcover's egocentric image observations
# (the network a real field needs: its size does not depend on the field) and frontier guidance.
# The study does not state its obstacle count; its static case (min 32 steps on 36 cells) implies K = 3.
name: study_6x6_moving_egocentric
description: Source-study task, 6×6 grid, one UAV, moving obstacles (K = 3), egocentric observations, frontier guidance.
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
rewards: {new_cell: 10, collision: -1, revisit: -0.1}
observation:
  preset: egocentric
  guidance_planner: frontier
episode:
  max_steps: 400
training:
  # imitation warm-start from the frontier planner (about 1 minute), then PPO fine-tuning
  timesteps: 300000
  quick_timesteps: 40960
  n_envs: 32
  seed: 0
  imitation: {planner: frontier, steps_per_round: 30000, rounds: 4, epochs: 8}
  ppo: {n_steps: 128, batch_size: 512, n_epochs: 4, learning_rate: 0.0001, ent_coef: 0.001, clip_range: 0.1, gae_lambda: 0.95, gamma: 0.97}
  eval_every: 100000
  eval_episodes: 50
  checkpoint_every: 100000
