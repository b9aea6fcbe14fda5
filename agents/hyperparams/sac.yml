# SAC on FaultAircraft-v0 (rl-baselines3-zoo layout). Tuned for a 2-core CPU:
# - 8 batched envs and 2 gradient steps per step: one gradient step per 4 transitions, so the
#   env (cheap) runs four times as many steps as the networks (costly) learn from;
# - the learning rate decays linearly from 5e-4 to 0 (rl-zoo's lin_X). At a constant 3e-4
#   (4 envs, 1M steps, package 0.2.0) validation survival swung between 45 % and 100 % from
#   one 50k-step score to the next until the end, and the final model was a draw: 98 % and
#   72 % default-suite survival for seeds 0 and 3 (agents/seeds/sac_4envs_lr3e-4). With the
#   decay (and 1-step returns) they narrow to 83-100 % over the last 200k steps; five seeds
#   (agents/seeds/sac_1step) survive 85.5, 88.5, 97, 99 and 100 % of the default suite (94 %
#   over the five; score 28.5 [27.6, 29.5]), a sixth 82 %: still short of 100 % every time;
# - 3-step returns (n_steps 3, SB3's NStepReplayBuffer, whose returns stop at an episode's end
#   or time limit): the crash penalty reaches the states before it in a third of the backups.
#   The same five seeds and budget (agents/seeds/sac) reach 87-100 % validation survival by
#   600k steps instead of 53-90 %, and survive 100, 100, 100, 100 and 98.5 % of the default
#   suite (99.7 % over the five; score 46.6 [45.3, 47.9], IQM 46.2);
# - gSDE exploration starting small (log_std -3): a = 0 already holds the trim, and SAC's
#   default noise flew the aircraft into the ground before it learned anything;
# - crash_penalty 200 (= 1 / (1 - gamma)) instead of the env's 1200: with a 1200 penalty in
#   one step beside rewards in [0, 1] the critic's targets spanned three orders of magnitude
#   and learning collapsed (50 % validation survival at 250k steps, 0 % at 350k). The score
#   (100 x mean step reward, crashes 0) does not depend on the penalty.
# - gamma 0.995 (a 10 s horizon, as PPO's): with 0.99 (5 s) the crashes that remained came
#   late, 30-59 s into the episode, from slow drifts whose end lies beyond the horizon (one
#   run each, 0.2.0: 98 % survival and a score of 42.1 at 1M steps against 90 % and 29.2 for
#   gamma 0.99 and penalty 100 at 829k steps).
# Cost: 1.2M env steps = 300k gradient steps. `python benchmarks/bench_train.py --algo sac`
# measures 603-624 env-steps/s (151-156 gradient steps/s, 64x64 networks, one torch thread,
# idle 2-core machine, 3 runs; 736-792 for the 1-step YAML in an earlier, faster sitting), so
# a run takes 30-40 min with its validation scores (seed 5 took 39 min beside evaluations);
# the five seeds took 96 min each running five at a time on the two cores.
# - CAPS (agents/actor.py): without it the actor's mean jumps by half its range from one step
#   to the next (the reward's smoothness term saturates, and an action-rate penalty in the reward
#   did not change that); the temporal weight makes consecutive commands agree, the spatial one
#   nearby states'.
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
  caps: {temporal: 5.0, spatial: 2.5, sigma: 0.05}
