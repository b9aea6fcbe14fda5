"""Time to the first step on a fresh install: ``python benchmarks/bench_cold_start.py``.

A fresh clone or install has no numba cache, so its first run compiles the kernels (and says
so). Each run here is a new process, and times in order: the import, ``gymnasium.make`` (the
trim: its kernels), the first step, the batched env's first step, and the first action of
``lqr`` and ``sdre`` (their linearizations). A cold run starts on an empty
``NUMBA_CACHE_DIR``; the reference, in the same sitting, is the same process again on the
cache that run left (what every later run costs). Cold and warm runs alternate, and each stage
prints min / median / max over the runs. Quote medians: these machines are shared.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("import", "gym.make", "first step", "batched first step", "lqr, sdre: first action")

# one process's stages, printed as JSON on its last line; only what a user's first run does
_PROBE = """
import json, time
t = [time.perf_counter()]
import gymnasium as gym
import numpy as np
import fault_aircraft_env
from fault_aircraft_env.baselines import make_policy
from fault_aircraft_env.vector_env import FaultAircraftVectorEnv
t.append(time.perf_counter())
env = gym.make("FaultAircraft-v0")
t.append(time.perf_counter())
obs, _ = env.reset(seed=0)
env.step(np.zeros(6, np.float32))
t.append(time.perf_counter())
batch = FaultAircraftVectorEnv(num_envs=4)
batch.reset(seed=0)
batch.step(np.zeros((4, 6), np.float32))
t.append(time.perf_counter())
for name in ("lqr", "sdre"):
    make_policy(name, env.unwrapped).predict(obs, deterministic=True)
t.append(time.perf_counter())
print(json.dumps([b - a for a, b in zip(t, t[1:])]))
"""


def stages(cache_dir: str | None) -> dict[str, float]:
    """Seconds per stage of one new process; ``cache_dir`` is its ``NUMBA_CACHE_DIR`` (None:
    numba's default, the package's own ``__pycache__``)."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    done = subprocess.run([sys.executable, "-c", _PROBE], cwd=ROOT, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"the probe failed (exit {done.returncode}):\n{done.stderr}")
    return dict(zip(STAGES, json.loads(done.stdout.splitlines()[-1]), strict=True))


def _runs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--runs {text}: allowed is an integer >= 1")
    return n


def main(argv=None) -> dict[str, list[dict[str, float]]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=_runs, default=3, help="cold runs, each followed by a warm one (default 3)")
    args = ap.parse_args(argv)
    print(f"{os.cpu_count()} cores, Python {sys.version.split()[0]}")
    out: dict[str, list[dict[str, float]]] = {"cold": [], "warm": []}
    for _ in range(args.runs):
        with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
            out["cold"].append(stages(cache))
            out["warm"].append(stages(cache))
    for kind, runs in out.items():
        runs_total = [sum(r.values()) for r in runs]
        print(f"{kind} ({len(runs)} runs){'':14s}s     min  median     max")
        for name in (*STAGES, "total"):
            v = runs_total if name == "total" else [r[name] for r in runs]
            print(f"  {name:24s} {min(v):7.1f} {statistics.median(v):7.1f} {max(v):7.1f}")
    return out


if __name__ == "__main__":
    main()
