"""Cost of one control step of each classical baseline: ``python benchmarks/bench_baselines.py``.

Flies each policy through a rudder jam at 4000 m, Mach 0.5 (onset 5 s, 40 s episode),
timing only ``policy.predict`` calls; the design work at reset and at detection is
included, spread over the steps. Targets: sdre under 1 ms per step, mpc at most 2 ms. ``mpc``
is timed with each QP solver it offers (DAQP, its default, and OSQP), in the same run, with
sensor noise on so that the constraints and warm starts see a moving problem.
"""

from __future__ import annotations

import time

import numpy as np

from fault_aircraft_env.baselines import POLICIES, make_policy
from fault_aircraft_env.baselines.mpc import SOLVERS
from fault_aircraft_env.env import FaultAircraftEnv

OPTIONS = {
    "failure": {"type": "rudder_jam", "angle_deg": 2.0, "onset_s": 5.0},
    "initial": {"altitude_m": 4000.0, "mach": 0.5, "heading_deg": 0.0},
}


def main() -> dict:
    out = {}
    runs = [(name, name, {}, {}) for name in POLICIES]
    runs += [(f"mpc[{s}]", "mpc", {"solver": s}, {"sensor_noise": 0.01}) for s in SOLVERS]
    for label, name, kwargs, env_kwargs in runs:
        env = FaultAircraftEnv(episode_s=40.0, **env_kwargs)
        pol = make_policy(name, env, **kwargs)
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
        out[label] = 1e3 * spent / steps
        print(f"{label:14s} {out[label]:8.3f} ms per control step")
    return out


if __name__ == "__main__":
    main()
