"""Cost of one control step of each classical baseline: ``python benchmarks/bench_baselines.py``.

Flies each policy through a rudder jam at 4000 m, Mach 0.5 (onset 5 s, 40 s episode),
timing only ``policy.predict`` calls; the design work at reset and at detection is
included, spread over the steps. Target: sdre under 1 ms per step.
"""

from __future__ import annotations

import time

import numpy as np

from baselines import POLICIES, make_policy
from fault_aircraft_env.env import FaultAircraftEnv

OPTIONS = {
    "failure": {"type": "rudder_jam", "angle_deg": 2.0, "onset_s": 5.0},
    "initial": {"altitude_m": 4000.0, "mach": 0.5, "heading_deg": 0.0},
}


def main() -> dict:
    out = {}
    for name in POLICIES:
        env = FaultAircraftEnv(episode_s=40.0)
        pol = make_policy(name, env)
        spent, steps = 0.0, 0
        for rep in range(2):
            obs, _ = env.reset(seed=rep, options=OPTIONS)
            start = True
            for _ in range(800):
                t0 = time.perf_counter()
                a, _ = pol.predict(obs, episode_start=np.array([start]))
                spent += time.perf_counter() - t0
                steps += 1
                start = False
                obs, _, te, tr, _ = env.step(a)
                if te or tr:
                    break
        out[name] = 1e3 * spent / steps
        print(f"{name:5s} {out[name]:8.3f} ms per control step")
    return out


if __name__ == "__main__":
    main()
