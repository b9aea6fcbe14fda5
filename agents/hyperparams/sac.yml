# SAC on FaultAircraft-v0 (rl-baselines3-zoo layout). Tuned for a 2-core CPU:
# - 4 batched envs and 2 gradient steps per step: one gradient step per 2 transitions, so the
#   env (cheap) runs twice as many steps as the networks (costly) learn from;
# - gSDE exploration starting small (log_std -3): a = 0 already holds the trim, and SAC's
#   default noise flew the aircraft into the ground before it learned anything;
# - crash_penalty 200 (= 1 / (1 - gamma)) instead of the env's 1200: with a 1200 penalty in
#   one step beside rewards in [0, 1] the critic's targets spanned three orders of magnitude
#   and learning collapsed (50 % validation survival at 250k steps, 0 % at 350k). The score
#   (100 x mean step reward, crashes 0) does not depend on the penalty.
# - gamma 0.995 (a 10 s horizon, as PPO's): with 0.99 (5 s) the crashes that remained came
#   late, 30-59 s into the episode, from slow drifts whose end lies beyond the horizon. On
#   the default suite, 1M steps: 98 % survival and a score of 42.1 (heading error 5.5 deg)
#   against 90 % and 29.2 (17.2 deg) for gamma 0.99 and penalty 100 at 829k steps.
# Cost: 126-141 gradient steps/s with 64x64 networks on an idle 2-core machine (one or two
# torch threads; `python benchmarks/bench_train.py`), so 1M env steps (500k gradient steps)
# take about 60-70 min, validation included; the documented run took 70 min with --threads 1,
# its first 30 min beside three other runs.
FaultAircraft-v0:
  n_envs: 4
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"  # rl-zoo's form: VecNormalize arguments
  env_kwargs: {crash_penalty: 200.0}
  learning_rate: 3.0e-4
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
