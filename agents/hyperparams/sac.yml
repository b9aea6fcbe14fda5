# SAC on FaultAircraft-v0. Its gradient steps, not the env, set its speed; 64x64 networks keep them
# cheap. Its throughput was not benchmarked for this release.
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
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [64, 64]}
