# The source study's 6×6 grid, one drone, moving obstacles, with the study's own observations (`study`
# preset) and network: the replication of its PPO row (policies/study_6x6_moving_plain). The same task
# with farmcover's best learned setting is scenarios/study_6x6_moving.yaml.
# The study does not state its obstacle count; its static case (min 32 steps on 36 cells) implies K = 3.
name: study_6x6_moving_plain
description: Source-study replication, 6×6 grid, one UAV, moving obstacles (K = 3), study observations.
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
  preset: study
episode:
  max_steps: 400
training:
  # tuned for this task (PPO defaults elsewhere: n_envs 16, n_steps 256, n_epochs 4): more parallel
  # episodes per update and more epochs per batch learn the 6×6 task in fewer agent-steps
  timesteps: 2500000
  quick_timesteps: 100000
  n_envs: 32
  seed: 0
  net_arch: [64, 64]
  activation: tanh
  ppo: {n_steps: 128, batch_size: 512, n_epochs: 10, learning_rate: 0.0003, ent_coef: 0.005, gae_lambda: 0.95, gamma: 0.97}
  eval_every: 100000
  eval_episodes: 50
  checkpoint_every: 100000
