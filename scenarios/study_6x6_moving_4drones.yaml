# Multi-drone version of the source study's moving-obstacle task: 6×6 grid, 4 drones, 3 single-cell
# obstacles doing a uniform random walk at half the drone speed (the study's density, 3 per 36 cells).
name: study_6x6_moving_4drones
description: 6×6 grid, 4 UAVs, 3 moving grid obstacles (study settings).
field:
  grid: {rows: 6, cols: 6}
cell:
  size_m: 10
fleet:
  count: 4
  start: [[0, 0], [0, 5], [5, 0], [5, 5]]
clouds:
  model: grid
  count: 3
  move_every: 2
# the study's information: each decision sees where the obstacles are now, nothing of where they go
forecast: {mode: none}
rewards: {new_cell: 10, collision: -1, revisit: -0.1}
observation:
  # the study's vector observation with the frontier-rollout planner's next step on the map
  preset: study_guided
  guidance_planner: frontier-rollout
episode:
  max_steps: 400
training:
  # imitation warm-start from the frontier-rollout planner, then PPO fine-tuning of the shared policy
  timesteps: 300000
  quick_timesteps: 40960
  n_envs: 32
  net_arch: [64, 64]
  activation: tanh
  imitation: {planner: frontier-rollout, steps_per_round: 30000, rounds: 3, epochs: 6}
  ppo: {n_steps: 128, batch_size: 512, n_epochs: 4, learning_rate: 0.0001, ent_coef: 0.001, clip_range: 0.1, gae_lambda: 0.95, gamma: 0.97}
  eval_every: 100000
  eval_episodes: 50
  checkpoint_every: 100000
