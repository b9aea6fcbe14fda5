"""How ``lqr_soft_stab``'s factor was chosen: ``python scripts/stabilizer_restraint.py``.

Flies ``lqr`` with its post-elevator-jam stabilizer weight restrained by each factor
(``stabilizer_restraint``: Bryson's allowed stabilizer motion divided by it; 1 is ``lqr``,
30 is ``lqr_soft_stab``) through a suite, by default ``validation_hard`` (the validation
seeds, not the hard suite's), and prints survival and score overall and on the single
elevator jams.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fault_aircraft_env.baselines import make_policy
from fault_aircraft_env.baselines.lqr import check_stabilizer_restraint
from fault_aircraft_env.evaluation import run_suite
from fault_aircraft_env.suites import load_suite


def restrained(spec: str, env):
    """The policy for ``spec`` = ``lqr@FACTOR`` (module level, so worker processes can use it)."""
    return make_policy("lqr", env, stabilizer_restraint=float(spec.split("@", 1)[1]))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="validation_hard", help="a shipped suite name or JSON (default validation_hard)")
    ap.add_argument("--factors", default="1,3,10,30,100", help="comma-separated factors >= 1 (default 1,3,10,30,100)")
    args = ap.parse_args(argv)
    try:
        factors = [check_stabilizer_restraint(float(f)) for f in args.factors.split(",")]
        suite = load_suite(args.suite)
    except (ValueError, OSError) as exc:  # a bad factor, or float()'s "could not convert string to float: 'x'"
        ap.error(f"{exc}")
    specs = [f"lqr@{f:g}" for f in factors]
    rows = run_suite(specs, suite, restrained)
    print(f"{'factor':>8}  {'survival':>8}  {'score':>6}  {'elevator jams: survived':>24}  {'score':>6}")
    for f, spec in zip(factors, specs, strict=True):
        survived = np.array([r["survived"] for r in rows[spec]])
        score = np.array([r["score"] for r in rows[spec]])
        jam = np.array([r["failure_type"] == "elevator_jam" for r in rows[spec]])
        jam_score = f"{score[jam].mean():6.1f}" if jam.any() else "     -"
        print(
            f"{f:8g}  {survived.mean():8.0%}  {score.mean():6.1f}  "
            f"{f'{survived[jam].sum()} / {jam.sum()}':>24}  {jam_score}"
        )


if __name__ == "__main__":
    main()
