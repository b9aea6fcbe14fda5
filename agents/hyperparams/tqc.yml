# TQC (sb3-contrib) on FaultAircraft-v0.
FaultAircraft-v0:
  n_envs: 1
  n_timesteps: 100000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"  # rl-zoo's form: VecNormalize arguments
  learning_rate: 3.0e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: {net_arch: [64, 64], n_critics: 2}
