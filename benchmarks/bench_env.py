"""Speed of the environment: ``python benchmarks/bench_env.py``.

Steps/s and real-time factor (simulated s per wall s) for one env through
``gymnasium.make`` and for the batched env at 64 and 1024 envs, at default settings and
with moderate turbulence plus sensor noise, with zero actions (a = 0 holds the trim) so
episodes run their full length and autoresets are included at their natural rate.
Every figure is the best of three timed stretches (a shared machine's noise only ever
slows a stretch down), and the clean and rough 1024-env stretches alternate; beside them,
1024 envs stepped without a pause for ``--sustained-s`` seconds after a warm-up, which is
what a training run or a planner gets, and the share of the equations of motion's ceiling
(``bench_core.py``) each reaches.

The reference, measured in the same run: JSBSim's A320 stepped with ``fdm.run()`` and,
per step, 4 property writes and 15 reads (what an env step needs), at JSBSim's default
120 Hz, the best of four stretches run between the env measurements. Last, where a step
of 1024 envs goes: the kernel, the autoresets, the infos and the rest (one stretch, timed
around those calls). Targets (on 2 cores): one env 60k steps/s; 1024 envs 1.2M steps/s
(10x JSBSim); turbulence and noise at most 1.3x slower than clean; every episode damaged
(each of the five damage types) on an aircraft drawn with 10 % model uncertainty, at most
1.3x slower than clean (the per-aircraft parameters and the damaged model stay in the kernel).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import fault_aircraft_env  # noqa: F401
from fault_aircraft_env.failures import DAMAGE_TYPES


def single(steps: int, repeats: int = 3) -> float:
    """Steps/s of one env through ``gym.make``, the best of ``repeats`` stretches."""
    env = gym.make("FaultAircraft-v0")
    env.reset(seed=0)
    a = np.zeros(6, np.float32)
    for _ in range(200):
        env.step(a)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, te, tr, _ = env.step(a)
            if te or tr:
                env.reset()
        best = min(best, time.perf_counter() - t0)
    return steps / best


def batched(n: int, steps: int, settings: dict[str, dict], repeats: int = 3) -> dict[str, tuple[float, float]]:
    """For each of ``settings`` (name -> env kwargs): env-steps/s, the best of ``repeats``
    timed stretches of ``steps`` steps, and the episodes that ended per step over all
    stretches (each is an autoreset at the next step). The settings' stretches alternate, so
    a ratio between them compares the same minutes of a shared machine, whose noise only
    ever slows a stretch down."""
    envs = {k: gym.make_vec("FaultAircraft-v0", num_envs=n, **kw) for k, kw in settings.items()}
    a = np.zeros((n, 6), np.float32)
    for e in envs.values():
        e.reset(seed=0)
        for _ in range(20):
            e.step(a)
    best = dict.fromkeys(envs, float("inf"))
    ended = dict.fromkeys(envs, 0)
    for _ in range(repeats):
        for k, e in envs.items():
            t0 = time.perf_counter()
            for _ in range(steps):
                _, _, te, tr, _ = e.step(a)
                ended[k] += int(np.count_nonzero(te | tr))
            best[k] = min(best[k], time.perf_counter() - t0)
    return {k: (n * steps / best[k], ended[k] / (repeats * steps)) for k in envs}


def sustained(n: int, seconds: float, warm_s: float = 2.0) -> tuple[float, float]:
    """Env-steps/s of ``n`` batched envs stepped without a pause for ``seconds`` after a
    warm-up of ``warm_s``, autoresets at their natural rate: what a training run or a planner
    gets, where the best of short stretches right after a reset is what the kernel can do.
    Also the episodes that ended per step."""
    env = gym.make_vec("FaultAircraft-v0", num_envs=n)
    env.reset(seed=0)
    a = np.zeros((n, 6), np.float32)
    t_end = time.perf_counter() + warm_s
    while time.perf_counter() < t_end:
        env.step(a)
    steps = ended = 0
    t0 = time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < seconds:
        _, _, te, tr, _ = env.step(a)
        ended += int(np.count_nonzero(te | tr))
        steps += 1
    return n * steps / elapsed, ended / max(steps, 1)


def eom_limit() -> tuple[float, int]:
    """The env-steps/s the equations of motion alone allow on every core (bench_core's ceiling:
    five evaluations a decision at one RK4 substep), and the cores."""
    import importlib.util
    import os
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("bench_core", Path(__file__).with_name("bench_core.py"))
    core = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(core)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return cores / (5.0 * core.eom_seconds()), cores


def step_parts(n: int, steps: int) -> dict[str, float]:
    """Where a step of ``n`` batched envs goes: ms per step in the kernel (``FaultTask.step``),
    the autoresets (``reset_many``), the infos (``info_batch``) and the rest, over one stretch,
    by timers around those three methods."""
    from fault_aircraft_env.task import FaultTask

    spent = dict.fromkeys(("step", "reset_many", "info_batch"), 0.0)
    originals = {name: getattr(FaultTask, name) for name in spent}

    def timed(name, fn):
        def wrapper(self, *args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(self, *args, **kwargs)
            finally:
                spent[name] += time.perf_counter() - t0

        return wrapper

    envs = gym.make_vec("FaultAircraft-v0", num_envs=n)
    envs.reset(seed=0)
    a = np.zeros((n, 6), np.float32)
    for _ in range(20):
        envs.step(a)
    try:
        for name, fn in originals.items():
            setattr(FaultTask, name, timed(name, fn))
        t0 = time.perf_counter()
        for _ in range(steps):
            envs.step(a)
        total = time.perf_counter() - t0
    finally:
        for name, fn in originals.items():
            setattr(FaultTask, name, fn)
    out = {k: 1e3 * v / steps for k, v in spent.items()}
    return out | {"rest": 1e3 * total / steps - sum(out.values())}


def jsbsim_a320():
    """JSBSim's A320 stepped with fdm.run() and, per step, 4 property writes and 15 reads:
    a function that runs a stretch of ``steps`` steps and returns its steps/s, and the dt."""
    import jsbsim

    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.load_model("A320")
    for prop, val in (("ic/h-sl-ft", 13000.0), ("ic/vc-kts", 250.0), ("ic/gamma-deg", 0.0)):
        fdm.set_property_value(prop, val)
    fdm.run_ic()
    writes = ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm", "fcs/throttle-cmd-norm")
    reads = (
        "position/h-sl-ft velocities/vc-kts attitude/phi-rad attitude/theta-rad attitude/psi-rad "
        "velocities/p-rad_sec velocities/q-rad_sec velocities/r-rad_sec aero/alpha-rad aero/beta-rad "
        "velocities/h-dot-fps accelerations/n-pilot-z-norm fcs/elevator-pos-rad fcs/aileron-pos-rad "
        "fcs/rudder-pos-rad"
    ).split()

    def stretch(steps: int) -> float:
        t0 = time.perf_counter()
        for _ in range(steps):
            for w in writes:
                fdm.set_property_value(w, 0.0)
            fdm.run()
            for r in reads:
                fdm.get_property_value(r)
        return steps / (time.perf_counter() - t0)

    return stretch, fdm.get_delta_t()


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000, help="single-env steps per stretch (JSBSim: the same)")
    ap.add_argument("--sustained-s", type=float, default=10.0, help="seconds of the sustained 1024-env stretch")
    args = ap.parse_args(argv)
    dt = gym.make("FaultAircraft-v0").unwrapped.dt
    rough = {"turbulence": "moderate", "sensor_noise": 0.01}
    damaged = {"failure_types": DAMAGE_TYPES, "model_uncertainty": 0.1}
    jsb, ref_dt = jsbsim_a320()
    refs = [jsb(args.steps)]  # JSBSim between the env measurements: its best covers the same minutes
    runs: dict[str, tuple[float, float | None]] = {"single": (single(args.steps), None)}
    refs.append(jsb(args.steps))
    runs |= batched(64, 2000, {"batch64": {}})
    refs.append(jsb(args.steps))
    runs |= batched(1024, 600, {"batch1024": {}, "batch1024_turb_noise": rough, "batch1024_damage": damaged})
    refs.append(jsb(args.steps))
    runs["batch1024_sustained"] = sustained(1024, args.sustained_s)
    refs.append(jsb(args.steps))
    ref = max(refs)
    out = {k: v for k, (v, _) in runs.items()}
    for k, (v, ended) in runs.items():
        resets = "" if ended is None else f"   autoresets/step {ended:5.2f}"
        print(f"{k:22s} {v:12,.0f} env-steps/s   real-time factor {v * dt:10,.0f}x   {v / ref:5.2f}x JSBSim{resets}")
    rtf = ref * ref_dt
    print(f"{'jsbsim_a320':22s} {ref:12,.0f} steps/s       real-time factor {rtf:10,.0f}x   (best of {len(refs)})")
    print(f"turbulence + noise cost {out['batch1024'] / out['batch1024_turb_noise']:.2f}x clean (1024 envs)")
    print(f"damage + model uncertainty cost {out['batch1024'] / out['batch1024_damage']:.2f}x clean (1024 envs)")
    parts = step_parts(1024, 600)
    print("a step of 1024 envs, ms: " + ", ".join(f"{k} {v:.3f}" for k, v in parts.items()))
    limit, cores = eom_limit()
    print(
        f"the equations of motion alone allow {limit:,.0f} env-steps/s on {cores} cores: the best 1024-env "
        f"stretch reaches {out['batch1024'] / limit:.0%} of it, the sustained stepping "
        f"{out['batch1024_sustained'] / limit:.0%}"
    )
    return out | {"jsbsim_a320": ref, "eom_limit": limit}


if __name__ == "__main__":
    main()
