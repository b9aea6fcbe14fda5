# PPO on FaultAircraft-v0 (rl-baselines3-zoo layout: one file per algorithm, keyed by env id).
# 64 batched envs through the SB3 adapter, a rollout of 64 x 256 steps: PPO's cost is the
# env's, which the batched kernel makes cheap. Reward normalisation with clipping, as rl-zoo's
# continuous-control settings; gamma 0.995 (a 10 s horizon) for drifts that end in a crash
# seconds after they start. CAPS (agents/actor.py) on the mean command, whose chatter the
# reward's saturating smoothness term does not charge for; its weights are a tenth of SAC's,
# as PPO's loss is one of normalised advantages, far below SAC's action values
# (docs/learned_agents.md has the pilots that chose them).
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
# this project's own options, which only train.py reads: rl-zoo3 hands every key of the
# env id's section to the algorithm, and SB3's refuses these
train_py_only:
  caps: {temporal: 0.3, spatial: 0.15, sigma: 0.05}
