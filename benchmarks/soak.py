"""Soak the batched env: ``python benchmarks/soak.py --steps 1000000`` (``--damage`` or
``--extreme`` too).

Steps ``FaultAircraft-v0`` batched (64 envs by default) with random failures (including
combined ones and hard-suite disturbances; with ``--damage`` also every damage type, on
aircraft drawn with the widest model uncertainty allowed; with ``--extreme`` every damage
type at the largest its spec allows) and random policies (uniform
noise, sticky bang-bang, and held extremes), and reports every NaN/inf in an observation or
reward, every uncaught exception, the terminations seen, and the resident memory at start
and end. Exit status 1 if anything went wrong.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
import traceback

import numpy as np

from fault_aircraft_env.failures import (
    CG_SHIFT_MAX_M,
    DAMAGE_TYPES,
    ICING_ETA_MAX,
    SURFACES,
    WING_SIDES,
    WING_TIP_SPAN_MAX,
)
from fault_aircraft_env.task import MAX_MODEL_UNCERTAINTY
from fault_aircraft_env.vector_env import FaultAircraftVectorEnv


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def extreme_damage(rng: np.random.Generator) -> list[dict]:
    """Two damage types at the limit of their specs, combined: a surface gone, the whole fin,
    half a wing, the heaviest icing, the c.g. at a corner of its range."""
    onset = float(rng.uniform(0.0, 20.0))
    sign = lambda: float(rng.choice([-1.0, 1.0]))  # noqa: E731
    build = {
        "effectiveness_loss": lambda: {"surface": str(rng.choice(SURFACES)), "effectiveness": 0.0},
        "icing": lambda: {"eta": ICING_ETA_MAX, "growth_s": 0.0},
        "cg_shift": lambda: {"dx_m": sign() * CG_SHIFT_MAX_M[0], "dy_m": sign() * CG_SHIFT_MAX_M[1], "growth_s": 0.0},
        "vertical_tail_loss": lambda: {"fraction": 1.0},
        "wing_tip_loss": lambda: {"span_fraction": WING_TIP_SPAN_MAX, "side": str(rng.choice(WING_SIDES))},
    }
    kinds = rng.choice(DAMAGE_TYPES, size=2, replace=False)
    return [{"type": str(k), "onset_s": onset, **build[str(k)]()} for k in kinds]


def soak(steps: int, n_envs: int = 64, seed: int = 0, damage: bool = False, extreme: bool = False) -> dict:
    types = ("engine_out", "rudder_jam", "elevator_jam", "aileron_jam", "stabilizer_jam", "none")
    extra: dict = {}
    if damage or extreme:
        types += DAMAGE_TYPES
        extra = {"model_uncertainty": MAX_MODEL_UNCERTAINTY, "combined_probability": 0.3}

    env = FaultAircraftVectorEnv(
        num_envs=n_envs,
        max_episode_steps=600,
        turbulence="severe",
        sensor_noise=0.05,
        sensor_bias=0.02,
        failure_types=types,
        thrust_remaining_range=(0.0, 0.7),
        onset_range_s=(0.0, 20.0),
        **extra,
    )
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    rss0 = rss_mb()
    bad, errors, terms = 0, [], {}
    sticky = rng.uniform(-1, 1, (n_envs, 6)).astype(np.float32)
    t0 = time.perf_counter()
    done = 0
    while done < steps:
        mode = (done // (n_envs * 200)) % 3
        if mode == 0:
            a = rng.uniform(-1, 1, (n_envs, 6)).astype(np.float32)
        elif mode == 1:
            flip = rng.uniform(size=(n_envs, 6)) < 0.05
            sticky[flip] = -sticky[flip]
            a = np.sign(sticky).astype(np.float32)
        else:
            a = (rng.normal(0, 0.1, (n_envs, 6)) + rng.choice([-50.0, 0.0, 50.0], (n_envs, 1))).astype(np.float32)
        if extreme:  # the next reset of every sub-env flies its own extreme case
            for i in range(n_envs):
                env.queue_options(i, {"failure": extreme_damage(rng)})
        try:
            obs, r, _te, _tr, info = env.step(a)
        except Exception:
            errors.append(traceback.format_exc())
            obs, _ = env.reset()
            continue
        bad += int((~np.isfinite(obs)).any(axis=1).sum() + (~np.isfinite(r)).sum())
        if "termination" in info:  # the step that ends an episode reports why (any autoreset mode)
            for k, m in zip(info["termination"], info["_termination"] & _te, strict=True):
                if m:
                    terms[k] = terms.get(k, 0) + 1
        done += n_envs
    wall = time.perf_counter() - t0
    return {
        "steps": done,
        "envs": n_envs,
        "nonfinite": bad,
        "exceptions": len(errors),
        "first_exception": errors[0] if errors else None,
        "terminations": terms,
        "rss_start_mb": rss0,
        "rss_end_mb": rss_mb(),
        "steps_per_s": done / wall,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--damage", action="store_true", help="every damage type too, on widely perturbed aircraft")
    ap.add_argument("--extreme", action="store_true", help="every damage type at its largest, combined, perturbed")
    args = ap.parse_args(argv)
    r = soak(args.steps, args.envs, args.seed, args.damage, args.extreme)
    for k, v in r.items():
        if k != "first_exception":
            print(f"{k:14s} {v:,.1f}" if isinstance(v, float) else f"{k:14s} {v}")
    if r["first_exception"]:
        print(r["first_exception"], file=sys.stderr)
    return 0 if r["nonfinite"] == 0 and r["exceptions"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
