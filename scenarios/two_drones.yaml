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
  # the guidance channel shows the frontier-rollout planner's next step (docs/training.md)
  guidance_planner: frontier-rollout
training:
  # imitation warm-start from frontier-rollout, then PPO fine-tuning: under 10 minutes on 2 cores in all
  # (the planner plays every step out to the end of the episode, so a step costs milliseconds);
  # make train runs quick_timesteps of PPO after the same warm-start
  timesteps: 61440
  quick_timesteps: 8192
  n_envs: 16
  imitation: {planner: frontier-rollout, steps_per_round: 20000, rounds: 2, epochs: 6}
  # potential-based shaping toward the guidance cell while training (docs/training.md)
  guidance_shaping: 1.0
  # fine-tuning: a small step size and clip range keep PPO close to the imitated policy
  ppo: {n_steps: 128, batch_size: 1024, n_epochs: 4, learning_rate: 0.0001, gamma: 0.99, ent_coef: 0.001, clip_range: 0.1}
  checkpoint_every: 20480
  eval_every: 20480
  eval_episodes: 50
