"""Check the ``recoverable`` labels against flight: ``python scripts/label_check.py``.

Flies every classical policy through the scenarios of each suite (the shipped ones, or
``--suite`` names or files) that are labelled unrecoverable, and lists each that one of
them flies through to the end. A label that says "no steady flight exists" for a scenario a
controller survives is wrong, so the list of every shipped suite is empty; the exit status
is 1 when it is not.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT)]

from fault_aircraft_env.agents.evaluation import evaluate  # noqa: E402
from fault_aircraft_env.suites import SUITE_NAMES, SuiteError, load_suite  # noqa: E402

CLASSICAL_ALL = "trim,lqr,lqr_soft_stab,sdre,indi,indi_prot,mpc,pca"


def survived_unrecoverable(suite: str, policies: str = CLASSICAL_ALL, workers: int | str = 1) -> list[tuple]:
    """(scenario id, the policies that flew it through) for each scenario of ``suite``
    labelled unrecoverable that one of ``policies`` survives; :func:`flown_through` has how
    they ended."""
    return [(sid, [p for p, _ in flown]) for sid, flown in flown_through(suite, policies, workers)]


def flown_through(suite: str, policies: str = CLASSICAL_ALL, workers: int | str = 1) -> list[tuple]:
    """(scenario id, [(policy, its episode row)]) for each scenario of ``suite`` labelled
    unrecoverable that one of ``policies`` survives."""
    doc = load_suite(suite)
    doc["scenarios"] = [sc for sc in doc["scenarios"] if not sc.get("recoverable", True)]
    if not doc["scenarios"]:
        return []
    res = evaluate(doc, policies, workers=workers, baseline="")
    through: dict[str, list] = {}
    for policy, rows in res.episodes.items():
        for row in rows:
            if row["survived"]:
                through.setdefault(row["scenario"], []).append((policy, row))
    return sorted(through.items())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", action="append", help=f"a suite name or file (default: all of {', '.join(SUITE_NAMES)})")
    ap.add_argument("--policy", default=CLASSICAL_ALL, help=f"as evaluate.py's (default: {CLASSICAL_ALL})")
    ap.add_argument("--workers", default="auto", help="as evaluate.py's")
    args = ap.parse_args(argv)
    wrong = 0
    for suite in args.suite or SUITE_NAMES:
        try:
            n = sum(not sc.get("recoverable", True) for sc in load_suite(suite)["scenarios"])
            found = flown_through(suite, args.policy, args.workers)
        except (SuiteError, ValueError) as exc:
            ap.error(str(exc))
        print(f"{suite}: {n} labelled unrecoverable, {len(found)} of them flown through")
        for sid, flown in found:
            ends = ", ".join(
                f"{p} (at the end {r['final_airspeed_err_m_s']:.0f} m/s off its speed, "
                f"{r['max_altitude_loss_m']:.0f} m lost at most)"
                for p, r in flown
            )
            print(f"  {sid}: {ends}")
        wrong += len(found)
    return 1 if wrong else 0


if __name__ == "__main__":
    raise SystemExit(main())
