# TQC (sb3-contrib; SBX's with --lib sbx) on FaultAircraft-v0: SAC's settings, CAPS included (see
# sac.yml for why each), with truncated quantile critics: two critics of 25 quantiles, 2 dropped
# per critic (the TQC paper's default for most tasks).
FaultAircraft-v0:
  n_envs: 8
  n_timesteps: 1200000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"  # rl-zoo's form: VecNormalize arguments
  env_kwargs: {crash_penalty: 200.0}
  learning_rate: lin_5.0e-4
  buffer_size: 1000000
  learning_starts: 2000
  batch_size: 256
  tau: 0.005
  gamma: 0.995
  train_freq: 1
  gradient_steps: 2
  use_sde: true
  sde_sample_freq: 8
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3, n_critics: 2}
  n_steps: 3
# this project's own options, which only train.py reads (sac.yml says why they sit apart)
train_py_only:
  caps: {temporal: 5.0, spatial: 2.5, sigma: 0.05}
