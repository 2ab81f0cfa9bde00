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
training:
  timesteps: 800000
  quick_timesteps: 200000
  n_envs: 32
  ppo: {n_steps: 128, batch_size: 1024, n_epochs: 4, learning_rate: 0.0005, gamma: 0.99, ent_coef: 0.01}
  # potential-based shaping toward the STC guidance path while training (docs/training.md)
  guidance_shaping: 1.0
  checkpoint_every: 50000
  eval_every: 50000
