# TQC (sb3-contrib) on FaultAircraft-v0: SAC's settings (see sac.yml for why each is chosen:
# 8 envs, 2 gradient steps per step, learning rate decaying linearly from 5e-4 to 0, gSDE
# from log_std -3, crash penalty 200, gamma 0.995, 3-step returns) with truncated quantile
# critics: two critics of 25 quantiles, 2 dropped per critic (the TQC paper's default for
# most tasks). Until package 0.3.0 this file kept SAC's former settings (4 envs, constant
# 3e-4, gamma 0.99, penalty 100, 1-step returns), on which one 300k-step run was measured.
# Cost: a TQC gradient step is about three times SAC's with one torch thread (50-56 against
# 151-156 per second; 198-222 env-steps/s; `python benchmarks/bench_train.py`, idle 2-core
# machine), so these 1.2M env steps (300k gradient steps) take about 1.5-2 h alone. The five documented seeds
# (README, Learned agents) train 300k env steps each (`--total-timesteps 300000`; the
# learning rate then decays to 0 over those 300k).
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
