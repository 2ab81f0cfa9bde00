# The source study's 6×6 grid, one drone, memory obstacles.
# The study does not state its obstacle count; its static case (min 32 steps on 36 cells) implies K = 3.
name: study_6x6_memory
description: Source-study replication, 6×6 grid, one UAV, memory obstacles (K = 3 single-cell obstacles).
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
# the study's memory task: the one-step forecast it gave its agent, the next obstacle cells, which are
# a draw that has not yet taken effect: a labelled oracle (docs/simulation.md)
forecast: {mode: oracle, oracle_steps: 1}
rewards: {new_cell: 10, collision: -1, revisit: -0.1}
observation:
  preset: study_memory
episode:
  max_steps: 400
training:
  # imitation warm-start from the frontier planner, then PPO (the observation holds no guidance, so the
  # imitated policy is only a start: docs/training.md)
  timesteps: 1500000
  quick_timesteps: 40960
  n_envs: 32
  net_arch: [64, 64]
  activation: tanh
  imitation: {planner: frontier, steps_per_round: 30000, rounds: 4, epochs: 8}
  ppo: {n_steps: 128, batch_size: 512, n_epochs: 10, learning_rate: 0.0003, ent_coef: 0.005, gae_lambda: 0.95, gamma: 0.97}
  eval_every: 100000
  eval_episodes: 50
  checkpoint_every: 100000
