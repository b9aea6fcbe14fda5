# DDPG on FaultAircraft-v0.
FaultAircraft-v0:
  n_envs: 1
  n_timesteps: 100000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"  # rl-zoo's form: VecNormalize arguments
  noise_type: normal
  noise_std: 0.1
  learning_rate: 1.0e-3
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  gamma: 0.99
  policy_kwargs: {net_arch: [64, 64]}
