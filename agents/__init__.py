"""Stable-Baselines3 glue for fault-aircraft-env: VecEnv adapter, residual RL, training,
callbacks and loading. The env package does not depend on this one."""
