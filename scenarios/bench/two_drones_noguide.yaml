# Training-throughput benchmark: scenarios/two_drones.yaml (the real NL parcel, 2 drones, wind shadows,
# egocentric images, the same PPO settings) with the guidance channel off and no imitation, so
# `farmcover train ... --timesteps 16384 --json` measures the simulator, observations and PPO alone.
# The shipped two_drones scenario adds the frontier-rollout planner's step at every step (docs/training.md).
name: bench_two_drones_noguide
description: Training throughput, two_drones without guidance or imitation.
field:
  path: ../fields/f2c-test-parcel-nl.json
cell:
  camera: {altitude_m: 60, sensor_width_mm: 13.2, focal_length_mm: 8.8, image_width_px: 5472, side_overlap: 0.75}
fleet:
  count: 2
  speed_mps: 8
clouds:
  model: wind
  wind_speed_mps: 8
  wind_from_deg: 270
  shadow_fraction: 0.15
observation:
  preset: egocentric
  guidance: false
training:
  timesteps: 16384
  n_envs: 16
  ppo: {n_steps: 128, batch_size: 1024, n_epochs: 4, learning_rate: 0.0001, gamma: 0.99, ent_coef: 0.001, clip_range: 0.1}
  checkpoint_every: 100000
  eval_every: 100000
  eval_episodes: 10
