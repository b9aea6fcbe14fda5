# SAC on FaultAircraft-v0 (rl-baselines3-zoo layout: one file per algorithm, keyed by env id).
# Why each setting (docs/training.md has the runs that chose them):
# - 8 batched envs, 2 gradient steps per step: one gradient step per 4 transitions, since the
#   env is cheap and the networks are not;
# - a learning rate decaying linearly to 0 (rl-zoo's lin_X): at a constant rate validation
#   survival swung from one score to the next until the end;
# - 3-step returns: the crash penalty reaches the states before it in a third of the backups;
# - gSDE starting small (log_std -3): a = 0 already holds the trim, and SAC's default noise
#   flies the aircraft into the ground before it learns anything;
# - crash_penalty 200 = 1 / (1 - gamma), not the env's episode length: a penalty three orders
#   of magnitude above the step rewards made the critic's targets collapse learning. The score
#   (crashes 0) does not depend on it;
# - gamma 0.995 (a 10 s horizon, as PPO's): the crashes left at 0.99 came from drifts longer
#   than its 5 s;
# - CAPS (agents/actor.py): without it the actor's mean jumps by half its range from one step
#   to the next, which the reward's saturating smoothness term does not charge for;
# - trim_offset_penalty (agents/shaping.py): a control weight on the offset from trim, as LQR's
#   R. The env's reward charges no mix of the redundant effectors, and without it SAC tracked
#   worse (docs/learned_agents.md "A trim-offset penalty"). Plain agents only: residual runs
#   train without it.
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
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3}
  n_steps: 3
# this project's own options, which only train.py reads: rl-zoo3 hands every key of the
# env id's section to the algorithm, and SB3's refuses these
train_py_only:
  caps: {temporal: 5.0, spatial: 2.5, sigma: 0.05}
  trim_offset_penalty: 0.5
