"""The classical-controller tables of docs/baselines.md, regenerated:
``python scripts/classical_table.py --suite damage --readme docs/baselines.md`` (and ``default``, ``hard``).

Flies the classical policies (or any ``--policy`` specs evaluate.py accepts) through one
suite with ``evaluate.py``, and prints a Markdown table: survival and score over all
scenarios, survivals per failure group (per damage type on the damage suite, each alone and
with an engine loss or a jam), on the aircraft drawn with model uncertainty where the suite
has them, and how the lost episodes ended. With ``--readme`` it replaces the block between
``<!-- classical:SUITE:start -->`` and ``<!-- classical:SUITE:end -->`` of that file
(written atomically).
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "scripts")]

from leaderboard import replace_block  # noqa: E402  (scripts/leaderboard.py, beside this one)

from fault_aircraft_env.agents.evaluation import evaluate  # noqa: E402
from fault_aircraft_env.atomic import atomic_write_text  # noqa: E402
from fault_aircraft_env.report import survival_text  # noqa: E402
from fault_aircraft_env.suites import SUITE_NAMES  # noqa: E402

DEFAULT_POLICIES = "none,trim,lqr,lqr_soft_stab,sdre,indi,indi_prot,mpc"


def markers(suite: str) -> tuple[str, str]:
    return f"<!-- classical:{suite}:start -->", f"<!-- classical:{suite}:end -->"


def table(results: dict) -> str:
    """The Markdown table of one ``evaluate.py`` results.json."""
    pols = results["policies"]
    groups = sorted({g for res in pols.values() for g in res["by_failure"]})
    perturbed = any("perturbed aircraft" in res["by_recoverability"] for res in pols.values())
    head = ["policy", "all: survival, score [95 % CI]", *groups, *(["perturbed aircraft"] if perturbed else [])]
    head.append("losses ended by")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, res in pols.items():
        s, bf, rec = res["summary"], res["by_failure"], res["by_recoverability"]
        lo, hi = s["score_ci95"]
        cells = [f"`{name}`", f"{survival_text(s['survival_rate'])}, {s['score']:.1f} [{lo:.1f}, {hi:.1f}]"]
        for g in groups:
            agg = bf.get(g)
            cells.append("-" if agg is None else f"{round(agg['survival_rate'] * agg['episodes'])} / {agg['episodes']}")
        if perturbed:
            pert = rec.get("perturbed aircraft")
            cells.append("-" if pert is None else f"{survival_text(pert['survival_rate'])} of {pert['episodes']}")
        ends = collections.Counter({k: v for k, v in s["terminations"].items() if k != "time_limit"})
        cells.append(", ".join(f"{k} {v}" for k, v in ends.most_common()) or "-")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", required=True, choices=SUITE_NAMES)
    ap.add_argument("--policy", default=DEFAULT_POLICIES, help=f"as evaluate.py's (default: {DEFAULT_POLICIES})")
    ap.add_argument("--workers", default="auto", help="as evaluate.py's")
    ap.add_argument(
        "--readme",
        type=Path,
        default=None,
        help="a Markdown page whose table block for the suite to replace (docs/baselines.md)",
    )
    args = ap.parse_args(argv)
    start, end = markers(args.suite)
    readme = None if args.readme is None else args.readme.resolve()
    text = ""
    if readme is not None:  # checked before anything is flown
        text = readme.read_text(encoding="utf-8") if readme.is_file() else ""
        if text.count(start) != 1 or text.count(end) != 1:
            ap.error(f"--readme {str(args.readme)!r}: needs a file with one {start} and one {end} line")
    try:
        results = evaluate(args.suite, args.policy, workers=args.workers).to_json()
    except ValueError as exc:
        print(f"classical_table.py: error: {exc}", file=sys.stderr)
        return 2
    md = table(results)
    print(md, end="")
    if readme is not None:
        current = readme.read_text(encoding="utf-8")  # read again: it may have changed while the suite flew
        if current.count(start) != 1 or current.count(end) != 1:
            raise SystemExit(f"{readme} lost its {start} / {end} lines while the suite flew")
        atomic_write_text(readme, replace_block(current, md, start, end))
        print(f"replaced the {args.suite} table of {readme}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
