"""How many RK4 substeps a decision needs: ``python benchmarks/bench_substeps.py``.

Flies LQR through the first ``--scenarios`` default-suite scenarios with RK4 substeps of
0.05 s (one per decision, the default), 0.025 s (two) and 0.0125 s (four), against a
reference with 0.003125 s (sixteen), and prints the largest deviation from the reference
over every step of every episode (altitude, airspeed, alpha, bank, elevator) and the
change of the suite's mean score, beside the batched env's speed at 1024 envs with each
substep. The closed loop feeds the deviations back, so this is the error a user sees.
"""

from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import numpy as np

import fault_aircraft_env  # noqa: F401
from fault_aircraft_env.baselines import make_policy
from fault_aircraft_env.evaluation import run_suite
from fault_aircraft_env.suites import load_suite

SUBSTEPS_S = (0.05, 0.025, 0.0125)
REFERENCE_S = 0.003125


def _lqr(name: str, env):
    return make_policy(name, env)


def fly(substep_s: float, n: int) -> list[dict]:
    suite = load_suite("default")
    return run_suite(["lqr"], suite, _lqr, episodes=n, env_overrides={"substep_s": substep_s}, history_for=n)["lqr"]


def speed(substep_s: float, n: int = 1024, steps: int = 200) -> float:
    envs = gym.make_vec("FaultAircraft-v0", num_envs=n, substep_s=substep_s)
    envs.reset(seed=0)
    a = np.zeros((n, 6), np.float32)
    for _ in range(20):
        envs.step(a)
    t0 = time.perf_counter()
    for _ in range(steps):
        envs.step(a)
    return n * steps / (time.perf_counter() - t0)


def deviation(rows: list[dict], ref: list[dict]) -> dict[str, float]:
    out = {"altitude_m": 0.0, "airspeed_m_s": 0.0, "alpha_deg": 0.0, "bank_deg": 0.0, "elevator_deg": 0.0}
    for r, q in zip(rows, ref, strict=True):
        h, g = r["_history"], q["_history"]
        k = min(len(h["t"]), len(g["t"]))
        x, y = h["x"][:k], g["x"][:k]
        V = np.linalg.norm(x[:, :3], axis=1) - np.linalg.norm(y[:, :3], axis=1)
        out["altitude_m"] = max(out["altitude_m"], float(np.abs(x[:, 11] - y[:, 11]).max()))
        out["airspeed_m_s"] = max(out["airspeed_m_s"], float(np.abs(V).max()))
        out["alpha_deg"] = max(out["alpha_deg"], math.degrees(float(np.abs(h["alpha"][:k] - g["alpha"][:k]).max())))
        out["bank_deg"] = max(out["bank_deg"], math.degrees(float(np.abs(x[:, 6] - y[:, 6]).max())))
        out["elevator_deg"] = max(out["elevator_deg"], math.degrees(float(np.abs(h["u"][:k, 2] - g["u"][:k, 2]).max())))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=int, default=50, help="default-suite scenarios to fly (default: 50)")
    args = ap.parse_args(argv)
    ref = fly(REFERENCE_S, args.scenarios)
    ref_score = float(np.mean([r["score"] for r in ref]))
    print(f"reference: substep {REFERENCE_S} s, LQR on {args.scenarios} default-suite scenarios, score {ref_score:.3f}")
    print(
        "substep s  max deviation: altitude m  airspeed m/s  alpha deg  bank deg  elevator deg  score change  1024 envs"
    )
    for dt in SUBSTEPS_S:
        rows = fly(dt, args.scenarios)
        d = deviation(rows, ref)
        score = float(np.mean([r["score"] for r in rows])) - ref_score
        print(
            f"{dt:9.4f}  {d['altitude_m']:24.4f}  {d['airspeed_m_s']:12.4f}  {d['alpha_deg']:9.5f}  "
            f"{d['bank_deg']:8.5f}  {d['elevator_deg']:12.5f}  {score:+12.4f}  {speed(dt):9,.0f}/s"
        )


if __name__ == "__main__":
    main()
