# TQC (sb3-contrib) on FaultAircraft-v0: SAC's settings (see sac.yml for why each is chosen)
# with truncated quantile critics. Two critics of 25 quantiles, 2 dropped per critic. It keeps
# SAC's former gamma 0.99 and crash penalty 100, 4 envs and constant learning rate, with which
# its one measured run was trained; sac.yml moved to 0.995 and 200, then to 8 envs and a
# learning rate decaying to 0 (not tried with TQC).
# Cost: 56-61 gradient steps/s with one torch thread, 94-96 with two, on an idle 2-core machine
# (`python benchmarks/bench_train.py`), so its 1M env steps (500k gradient steps) take 1.5-2.5 h.
# One run of 300k steps is documented (README, Learned agents).
FaultAircraft-v0:
  n_envs: 4
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"  # rl-zoo's form: VecNormalize arguments
  env_kwargs: {crash_penalty: 100.0}
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 2000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 2
  use_sde: true
  sde_sample_freq: 8
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3, n_critics: 2}
