"""``farmcover train --backend rllib``: RLlib PPO on the new API stack, one module shared by all drones."""
