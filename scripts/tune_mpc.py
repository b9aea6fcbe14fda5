"""Score MPC settings on the validation suites: ``python scripts/tune_mpc.py``.

Each setting (a JSON object of ``MPCPolicy`` keywords, and ``"servo_lags": true`` for a
design model with the actuators' own lags instead of ``lqr``'s effective ones) flies the
validation suites, never a suite the docs report; one line per setting prints survival
and score on each, beside ``lqr_soft_stab``'s. The default grid is the one the shipped design
was chosen from.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path[:0] = [str(Path(__file__).resolve().parents[1]), str(Path(__file__).resolve().parent)]

import tuning  # noqa: E402  (scripts/tuning.py, beside this one)

from fault_aircraft_env.baselines import make_policy  # noqa: E402
from fault_aircraft_env.baselines.mpc import MPCPolicy  # noqa: E402

DEFAULT_GRID = [
    {"servo_lags": True, "stabilizer_restraint": 1.0},
    {"stabilizer_restraint": 1.0},
    {"stabilizer_restraint": 1.0, "horizon": 20},
    {},
    {"horizon": 20},
]


def _make(spec: str, env):
    """``mpc:{json setting}`` or a classical policy's name (module level: worker processes pickle it)."""
    if not spec.startswith("mpc:"):
        return make_policy(spec, env)
    kw = json.loads(spec[len("mpc:") :])
    servo = kw.pop("servo_lags", False)
    pol = MPCPolicy.for_env(env, **kw)
    if servo and pol.lags is not None:
        pol.lags = pol.table[:, 3].copy()
    return pol


def _spec(setting: dict) -> str:
    return f"mpc:{json.dumps(setting, sort_keys=True)}"


def main(argv=None) -> int:
    return tuning.main(__doc__.splitlines()[0], DEFAULT_GRID, _make, _spec, argv)


if __name__ == "__main__":
    raise SystemExit(main())
