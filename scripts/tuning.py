"""What ``tune_indi.py`` and ``tune_mpc.py`` share: a grid of settings flown on the validation
suites only (never on a suite the docs report), one line per setting."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fault_aircraft_env.evaluation import run_suite  # noqa: E402
from fault_aircraft_env.report import survival_text  # noqa: E402
from fault_aircraft_env.suites import load_suite  # noqa: E402

VALIDATION = "validation,validation_hard,validation_damage"


def main(
    description: str,
    default_grid: list[dict],
    make: Callable,
    to_spec: Callable[[dict], str],
    argv=None,
    named_grids: dict[str, list[dict]] | None = None,
) -> int:
    """Parse ``--grid``, ``--suites`` and ``--workers``; fly ``lqr_soft_stab`` and each setting
    of the grid (``to_spec(setting)``, built by ``make(spec, env)``, a module-level function
    that worker processes pickle), and print a line each. ``named_grids``: grids ``--grid``
    may name instead of giving them as JSON."""
    named = named_grids or {}
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument(
        "--grid",
        default=None,
        help="JSON list of setting objects" + "".join(f", or {n}" for n in named) + " (default: the script's grid)",
    )
    ap.add_argument("--suites", default=VALIDATION, help=f"validation suites only (default: {VALIDATION})")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    try:
        grid = default_grid if args.grid is None else named.get(args.grid) or json.loads(args.grid)
    except json.JSONDecodeError as exc:
        ap.error(f"--grid {args.grid!r} is not valid JSON: {exc}")
    if not isinstance(grid, list) or not all(isinstance(g, dict) for g in grid):
        ap.error(f"--grid {args.grid!r}: allowed is a JSON list of objects")
    suites = args.suites.split(",")
    for name in suites:
        if not name.startswith("validation"):
            ap.error(f"--suites: {name!r} is not a validation suite; tune on those only")
    specs = ["lqr_soft_stab", *(to_spec(g) for g in grid)]
    results = {name: run_suite(specs, load_suite(name), make, workers=args.workers) for name in suites}
    print_rows(specs, suites, results)
    return 0


def print_rows(specs: Sequence[str], suites: Sequence[str], results: dict) -> None:
    for spec in specs:
        cells = []
        for name in suites:
            rows = results[name][spec]
            surv, score = np.mean([r["survived"] for r in rows]), np.mean([r["score"] for r in rows])
            cells.append(f"{name} {survival_text(surv):>7} {score:5.1f}")
        print(f"{spec:60s} " + "  ".join(cells), flush=True)
