"""Score INDI gain sets on the validation suites: ``python scripts/tune_indi.py``.

Each gain set (a JSON object of ``baselines.indi.GAINS`` overrides; ``{}`` is the shipped
design) flies the validation suites, never a suite the docs report, and one line per set
prints survival and score on each. ``--grid`` takes a JSON list of sets; the default grid
is the one the shipped gains were chosen from, varying one group of constants at a time
around them. ``lqr_soft_stab`` is scored alongside as the reference. ``--grid protection``
is the grid ``indi_prot``'s angle-of-attack limiter (``baselines.indi.PROTECTION``) was
chosen from, on the shipped gains.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

sys.path[:0] = [str(Path(__file__).resolve().parents[1]), str(Path(__file__).resolve().parent)]

import tuning  # noqa: E402  (scripts/tuning.py, beside this one)

from fault_aircraft_env.baselines import make_policy  # noqa: E402
from fault_aircraft_env.baselines.indi import INDIPolicy  # noqa: E402

DEFAULT_GRID = [
    {},
    {"filter_omega": 8.0},
    {"filter_omega": 16.0},
    {"k_ep": 0.5, "k_ei": 0.15},
    {"k_ep": 2.0, "k_ei": 0.5},
    {"k_theta": 0.8},
    {"k_theta": 2.0},
    {"vdot_omega": 0.5},
    {"vdot_omega": 2.0},
    {"k_tp": 1.5, "k_ti": 0.3},
    {"slow_pitch": 0.5},
    {"k_rate_q": 1.5},
    {"k_rate_q": 4.0},
]

PROTECTION_GRID = [{}] + [
    {"alpha_prot": math.radians(a), "k_alpha": k} for a in (8.0, 9.0, 10.0, 11.0) for k in (1.0, 2.0, 4.0)
]


def _make(spec: str, env):
    """``indi:{json gains}`` or any classical policy's name (module level: worker processes pickle it)."""
    if spec.startswith("indi:"):
        return INDIPolicy.for_env(env, gains=json.loads(spec[len("indi:") :]))
    return make_policy(spec, env)


def _spec(setting: dict) -> str:
    return f"indi:{json.dumps(setting, sort_keys=True)}"


def main(argv=None) -> int:
    return tuning.main(__doc__.splitlines()[0], DEFAULT_GRID, _make, _spec, argv, {"protection": PROTECTION_GRID})


if __name__ == "__main__":
    raise SystemExit(main())
