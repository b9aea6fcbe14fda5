"""Training throughput of the off-policy agents on a CPU: ``python benchmarks/bench_train.py``.

Builds SAC (and TQC) with the hyperparameters of ``agents/hyperparams/ALGO.yml``, as
``train.py`` does, and times ``learn`` for ``--steps`` env steps after a short warm-up
(the replay buffer filled past ``learning_starts``, the first gradient steps taken), once
per torch thread count. Prints env-steps/s and gradient steps/s; ``python train.py
--threads N`` sets the count (default: torch's own, one per core). Quote medians of
several runs: machines are shared.
"""

from __future__ import annotations

import argparse
import time

from agents.training import TrainError, _make_env, _schedule, algo_class, load_hyperparams, parse_overrides
from baselines import RESIDUAL_BASES


def measure(
    algo: str, threads: int, steps: int, residual: str | None, overrides: dict | None = None
) -> tuple[float, float]:
    import torch

    torch.set_num_threads(threads)
    hp = load_hyperparams(algo, overrides)
    n_envs = int(hp.pop("n_envs", 1))
    env_kwargs = dict(hp.pop("env_kwargs", None) or {})
    for key in ("n_timesteps", "normalize", "policy"):
        hp.pop(key, None)
    hp["learning_starts"] = 1000
    hp = {k: _schedule(v) for k, v in hp.items()}  # rl-zoo's lin_X, as train.py reads it
    venv = _make_env(n_envs, env_kwargs, 0, residual, 0.1)
    model = algo_class(algo)("MlpPolicy", venv, seed=0, device="cpu", **hp)
    model.learn(2000)  # warm-up: past learning_starts, kernels compiled, buffers touched
    t0, g0 = time.perf_counter(), model._n_updates
    model.learn(steps, reset_num_timesteps=False)
    dt = time.perf_counter() - t0
    venv.close()
    return steps / dt, (model._n_updates - g0) / dt


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algo", default="sac,tqc", help="comma-separated off-policy algorithms (default: sac,tqc)")
    ap.add_argument("--threads", default="1,2", help="torch thread counts to compare (default: 1,2)")
    ap.add_argument("--steps", type=int, default=6000, help="timed env steps per measurement (default: 6000)")
    ap.add_argument("--residual", choices=RESIDUAL_BASES, help="time the residual agent on this base")
    ap.add_argument(
        "--hyperparams", nargs="*", action="extend", metavar="KEY=VALUE", help="override the YAML, as train.py does"
    )
    args = ap.parse_args(argv)
    try:
        overrides = parse_overrides(args.hyperparams)
        for algo in args.algo.split(","):
            load_hyperparams(algo, overrides)  # every key taken by every algorithm, checked before timing
    except TrainError as exc:
        ap.error(str(exc))
    for algo in args.algo.split(","):
        for threads in (int(t) for t in args.threads.split(",")):
            env_sps, grad_sps = measure(algo, threads, args.steps, args.residual, overrides)
            print(f"{algo:4s} threads {threads}: {env_sps:7.0f} env-steps/s, {grad_sps:5.0f} gradient steps/s")


if __name__ == "__main__":
    main()
