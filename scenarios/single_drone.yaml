# One drone over a real 1.9 ha NRW parcel (fiboa example feature 2713, Apache-2.0), 60 m altitude.
name: single_drone
description: One UAV, real German parcel, camera at 60 m, wind-driven cloud shadows.
field:
  path: fields/fiboa-2713-feature.json
cell:
  camera: {altitude_m: 60, sensor_width_mm: 13.2, focal_length_mm: 8.8, image_width_px: 5472, side_overlap: 0.75}
fleet:
  count: 1
  speed_mps: 8
clouds:
  model: wind
  wind_speed_mps: 8
  wind_from_deg: 250
  shadow_fraction: 0.15
observation:
  preset: egocentric
  # the guidance channel shows the frontier-rollout planner's next step (docs/training.md)
  guidance_planner: frontier-rollout
training:
  # imitation warm-start from frontier-rollout, then PPO fine-tuning: a few minutes on 2 cores
  timesteps: 61440
  quick_timesteps: 8192
  n_envs: 16
  imitation: {planner: frontier-rollout, steps_per_round: 20000, rounds: 2, epochs: 6}
  guidance_shaping: 1.0
  ppo: {n_steps: 128, batch_size: 1024, n_epochs: 4, learning_rate: 0.0001, gamma: 0.99, ent_coef: 0.001, clip_range: 0.1}
  checkpoint_every: 20480
  eval_every: 20480
  eval_episodes: 50
