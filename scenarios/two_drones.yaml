# Two drones over a real 3.6 ha parcel in the Netherlands (Fields2Cover test parcel, BSD-3-Clause),
# cell size from a 20 MP 1-inch camera at 60 m with 75 % side overlap, westerly wind with drifting shadows.
name: two_drones
description: Two UAVs, real NL parcel, camera at 60 m, wind-driven cloud shadows.
field:
  path: fields/f2c-test-parcel-nl.json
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
training:
  # about 10 minutes on 2 cores (~1.7k agent-steps/s); make train runs quick_timesteps
  timesteps: 1000000
  quick_timesteps: 200000
  n_envs: 16
  # potential-based shaping toward the STC guidance path while training (docs/training.md): at equal steps it
  # raised the evaluation completion rate from 0.2 to 0.75 after 550k steps
  guidance_shaping: 1.0
  ppo: {n_steps: 128, batch_size: 1024, n_epochs: 4, learning_rate: 0.0003, gamma: 0.99, ent_coef: 0.01}
  checkpoint_every: 50000
  eval_every: 50000
