# PPO on FaultAircraft-v0 (rl-baselines3-zoo layout: one file per algorithm, keyed by env id).
# 64 batched envs through the SB3 adapter; a rollout is 64 x 256 = 16384 steps. The
# documented 10M-step run took 18.6 min on 2 CPU cores (about 9k env steps/s).
FaultAircraft-v0:
  n_envs: 64
  n_timesteps: 10000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_reward': 50.0, 'gamma': 0.995}"  # rl-zoo's form: VecNormalize arguments
  n_steps: 256
  batch_size: 4096
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: {pi: [128, 128], vf: [128, 128]}, log_std_init: -1.6}
