"""Speed of the flight-dynamics core: ``python benchmarks/bench_core.py``.

Prints RK4 steps/s for one aircraft called from Python (one ``advance`` call per step,
actuators and failures included), env-steps/s of the task kernel that both envs run
(``FaultTask.step``: actuators, the RK4 substeps, observation and reward per aircraft) for
batches of 64 and 1024 (at 1024 also with every damage type at once on aircraft drawn with
model uncertainty, as a cost relative to the intact batch: target at most 1.3x), the wall
time of a 6DOF trim, and of an env reset (a drawn start
and failure: the cruise trim, the post-failure trims that decide recoverability, the
first observation). Targets: 200k RK4 steps/s, 20 ms a trim.

It also times one evaluation of the equations of motion (``dynamics.eom``) in a compiled
loop, and prints the env-steps/s those evaluations alone would allow on every core: a
decision takes 4 per RK4 substep plus one for the outputs, so with the default one
substep ``cores / (5 x eom time)``. No env can step faster than that ceiling, whatever
else it does.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from numba import njit

from fault_aircraft_env.dynamics import N_OUT, eom
from fault_aircraft_env.failures import compile_failures, parse_failures
from fault_aircraft_env.params import N_PACKED, default_params
from fault_aircraft_env.simulate import WORK_SHAPE, actuator_table, advance
from fault_aircraft_env.task import FaultTask, TaskConfig
from fault_aircraft_env.trim import trim_engine_out, trim_normal


def _best(fn, repeat=5):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


# every damage type at once, in force from the start (what the damaged kernel costs at most)
DAMAGED = [
    {"type": "effectiveness_loss", "surface": "aileron", "effectiveness": 0.8, "onset_s": 0.0},
    {"type": "icing", "eta": 0.1, "onset_s": 0.0, "growth_s": 100.0},
    {"type": "cg_shift", "dx_m": -0.3, "dy_m": 0.05, "onset_s": 0.0, "growth_s": 100.0},
    {"type": "vertical_tail_loss", "fraction": 0.2, "onset_s": 0.0},
    {"type": "wing_tip_loss", "side": "right", "span_fraction": 0.05, "onset_s": 0.0},
]


@njit
def _eom_loop(x, u, p, n):
    xdot, y, wind = np.empty(12), np.empty(N_OUT), np.zeros(3)
    x = x.copy()
    acc = 0.0
    for _ in range(n):
        x[0] += 1e-9  # a new state each time, so nothing is hoisted out of the loop
        eom(x, u, 1.0, 1.0, 0.0, 0.0, wind, p, xdot, y)
        acc += xdot[0]
    return acc


def eom_seconds() -> float:
    """One evaluation of the equations of motion at the trim, in a compiled loop (the best of three)."""
    params = default_params()
    tr = trim_normal(params)
    p = params.packed()
    _eom_loop(tr.x, tr.u, p, 10)
    n = 1_000_000
    return _best(lambda: _eom_loop(tr.x, tr.u, p, n), 3) / n


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200_000)
    args = ap.parse_args(argv)
    params = default_params()
    tr = trim_normal(params)
    p, table = params.packed(), actuator_table(params)
    fault = compile_failures(parse_failures({"type": "engine_out", "engine": 1, "onset_s": 1.0}), params)
    wind = np.zeros(3)
    x, act, jam, y = tr.x.copy(), tr.u.copy(), np.full(4, np.nan), np.empty(N_OUT)
    work = np.empty(WORK_SHAPE)
    pd = np.empty(N_PACKED)
    cmd = tr.u.copy()
    advance(x, act, jam, cmd, fault, wind, 0.0, 0.02, 1, p, pd, table, True, y, work)  # compile / load cache

    def single():
        xx, aa, jj = tr.x.copy(), tr.u.copy(), np.full(4, np.nan)
        for i in range(args.steps):
            advance(xx, aa, jj, cmd, fault, wind, i * 0.02, 0.02, 1, p, pd, table, True, y, work)

    out = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "single_steps_per_s": args.steps / _best(single, 3),
    }
    # the task kernel the envs run (actuators, the RK4 substeps, observation, reward), intact, and
    # with every damage type at once from the start on aircraft drawn with model uncertainty
    cases = [(64, "", {}, {"type": "none"}), (1024, "", {}, {"type": "none"})]
    cases.append((1024, "_damaged", {"model_uncertainty": 0.1}, DAMAGED))
    for n, label, kw, failure in cases:
        task = FaultTask(TaskConfig(**kw), n)
        rngs = [np.random.default_rng(i) for i in range(n)]
        task.reset_many([(i, rngs[i], {"failure": failure}) for i in range(n)])
        actions = np.zeros((n, 6))
        task.step(actions)  # compile / load cache
        reps = max(1, 200_000 // n)

        def batch(reps=reps, task=task, actions=actions):
            for _ in range(reps):
                task.step(actions)

        out[f"task_kernel_{n}{label}_env_steps_per_s"] = reps * n / _best(batch, 3)
    out["damage_cost_1024_x_intact"] = out["task_kernel_1024_env_steps_per_s"] / out.pop(
        "task_kernel_1024_damaged_env_steps_per_s"
    )
    out["eom_ns"] = 1e9 * eom_seconds()
    n_sub = TaskConfig().n_substeps
    cores = os.cpu_count() or 1
    out["eom_ceiling_env_steps_per_s"] = cores * 1e9 / ((4 * n_sub + 1) * out["eom_ns"])
    out["trim_normal_us"] = 1e6 * _best(lambda: trim_normal(params), 20)
    out["trim_engine_out_us"] = 1e6 * _best(lambda: trim_engine_out(params), 20)
    task, rng = FaultTask(TaskConfig(), 1), np.random.default_rng(0)
    resets = 200
    out["reset_us"] = 1e6 * _best(lambda: [task.reset_many([(0, rng, None)]) for _ in range(resets)], 3) / resets
    for k, v in out.items():
        print(f"{k:32s} {v:,.1f}" if isinstance(v, float) else f"{k:32s} {v}")
    return out


if __name__ == "__main__":
    main()
