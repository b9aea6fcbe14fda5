# A2C on FaultAircraft-v0, batched envs.
FaultAircraft-v0:
  n_envs: 64
  n_timesteps: 2000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_reward': 50.0, 'gamma': 0.995}"  # rl-zoo's form: VecNormalize arguments
  n_steps: 16
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4
  ent_coef: 0.0
  policy_kwargs: {net_arch: {pi: [128, 128], vf: [128, 128]}, log_std_init: -1.0}
