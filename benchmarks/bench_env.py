"""Speed of the environment: ``python benchmarks/bench_env.py``.

Steps/s and real-time factor (simulated s per wall s) for one env through
``gymnasium.make`` and for the batched env at 64 and 1024 envs, at default settings,
with zero actions (a = 0 holds the trim) so episodes run their full length and
autoresets are included at their natural rate. Targets: 20k and 500k steps/s.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import fault_aircraft_env  # noqa: F401


def single(steps: int) -> float:
    env = gym.make("FaultAircraft-v0")
    env.reset(seed=0)
    a = np.zeros(6, np.float32)
    for _ in range(200):
        env.step(a)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    return steps / (time.perf_counter() - t0)


def batched(n: int, steps: int) -> float:
    envs = gym.make_vec("FaultAircraft-v0", num_envs=n)
    envs.reset(seed=0)
    a = np.zeros((n, 6), np.float32)
    for _ in range(20):
        envs.step(a)
    t0 = time.perf_counter()
    for _ in range(steps):
        envs.step(a)
    return n * steps / (time.perf_counter() - t0)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000, help="single-env steps")
    args = ap.parse_args(argv)
    dt = gym.make("FaultAircraft-v0").unwrapped.dt
    out = {"single": single(args.steps), "batch64": batched(64, 2000), "batch1024": batched(1024, 300)}
    for k, v in out.items():
        print(f"{k:10s} {v:12,.0f} env-steps/s   real-time factor {v * dt:10,.0f}x")
    return out


if __name__ == "__main__":
    main()
