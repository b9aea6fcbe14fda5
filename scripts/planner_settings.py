"""Fly the privileged planner with other settings: ``python scripts/planner_settings.py --suite
damage --scenarios damage-010,damage-032 --set noise=0.0 --set samples=64``.

Each named scenario of the suite is flown once with ``PlannerPolicy``'s settings overridden
by ``--set NAME=VALUE`` (numbers), printing its score (0 if lost), how it ended, the wall
time and the planner's note; the experiments page's planner figures come from it.
"""

from __future__ import annotations

import argparse
import inspect
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT)]

from fault_aircraft_env.baselines.planner import PlannerPolicy  # noqa: E402
from fault_aircraft_env.evaluation import _scenario_env_kwargs  # noqa: E402
from fault_aircraft_env.suites import SuiteError, load_suite  # noqa: E402
from fault_aircraft_env.vector_env import FaultAircraftVectorEnv  # noqa: E402

SETTINGS = [p for p in inspect.signature(PlannerPolicy).parameters if p != "task"]


def setting(text: str) -> tuple[str, float | int]:
    name, sep, value = text.partition("=")
    if not sep or name not in SETTINGS:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed is NAME=NUMBER with NAME one of {', '.join(SETTINGS)}")
    try:
        return name, int(value) if value.strip().lstrip("-").isdigit() else float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: {value!r} is not a number") from None


def fly(suite: dict, scenario: dict, kwargs: dict) -> tuple[float, str, float, dict]:
    env = FaultAircraftVectorEnv(1, autoreset_mode="Disabled", **_scenario_env_kwargs(suite, scenario, None))
    options = {"envs": [{"failure": scenario["failure"], "initial": scenario["initial"]}]}
    obs, _ = env.reset(seed=[scenario["seed"]], options=options)
    policy = PlannerPolicy.for_env(env, **kwargs)
    t0, total, ended = time.perf_counter(), 0.0, "time_limit"
    steps = env.config.episode_steps
    for k in range(steps):
        action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
        obs, r, terminated, _, info = env.step(action)
        total += float(r[0])
        if terminated[0]:
            ended = str(info["termination"][0])
            break
    score = 0.0 if ended != "time_limit" else 100.0 * total / steps
    return score, ended, time.perf_counter() - t0, policy.diagnostics[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", required=True)
    ap.add_argument("--scenarios", required=True, help="comma-separated scenario ids")
    ap.add_argument("--set", type=setting, action="append", default=[], metavar="NAME=VALUE")
    args = ap.parse_args(argv)
    try:
        suite = load_suite(args.suite)
    except SuiteError as exc:
        ap.error(str(exc))
    by_id = {sc["id"]: sc for sc in suite["scenarios"]}
    ids = args.scenarios.split(",")
    unknown = [i for i in ids if i not in by_id]
    if unknown:
        ap.error(f"--scenarios: {unknown} are not in suite {suite['name']!r}")
    kwargs = dict(args.set)
    for sid in ids:
        score, ended, wall, notes = fly(suite, by_id[sid], kwargs)
        note = notes.get("planner", "")[:80]
        print(f"{sid} {kwargs or 'defaults'}: score {score:.1f}, {ended}, {wall:.1f} s; {note}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
