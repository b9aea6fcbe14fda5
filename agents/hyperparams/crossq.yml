# CrossQ (Bhatt et al., ICLR 2024; SBX) on FaultAircraft-v0: SAC without target networks, its
# critic batch-normalised over the current and next states together, so that one gradient step
# per env step suffices. SBX only (no SB3 twin). Why each setting:
# - SAC's env settings, gamma, 3-step returns and small gSDE (agents/hyperparams/sac.yml says
#   why), so that the two differ in the learner alone;
# - one gradient step per env step on 8 envs (CrossQ's recipe of one update per transition
#   would be 8 here; its point is needing few), the policy updated every third, as its paper;
# - the paper's wide critic (1024 units) trades wall time on a CPU for sample efficiency; this
#   benchmark's budget is wall time, so the critic is SAC's size, batch-normalised;
# - no CAPS: SBX's CrossQ update has none (agents/actor_sbx.py covers SAC and TQC).
FaultAircraft-v0:
  n_envs: 8
  n_timesteps: 300000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_kwargs: {crash_penalty: 200.0}
  learning_rate: 1.0e-3
  buffer_size: 1000000
  learning_starts: 2000
  batch_size: 256
  gamma: 0.995
  train_freq: 1
  gradient_steps: 1
  policy_delay: 3
  use_sde: true
  sde_sample_freq: 8
  n_steps: 3
  policy_kwargs: {net_arch: {pi: [64, 64], qf: [256, 256]}, log_std_init: -3}
train_py_only:
  trim_offset_penalty: 0.5
