"""The ceiling of a shipped suite: ``python scripts/ceiling.py --suite frontier``.

Flies ``none`` and the privileged ``planner`` through the suite (``--backend ray`` for large
ones, as evaluate.py's) and writes ``fault_aircraft_env/data/ceiling/SUITE.json``: both
summaries, the planner's per-scenario results, the suite's version, the physics version, the
command and the commit. evaluate.py and the leaderboard read it to put scores on the scale
where ``none`` is 0 and the planner 100 (``fault_aircraft_env.ceiling``).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT)]

from fault_aircraft_env.agents.evaluation import evaluate  # noqa: E402
from fault_aircraft_env.atomic import atomic_write_json  # noqa: E402
from fault_aircraft_env.suites import SUITE_NAMES  # noqa: E402

OUT = ROOT / "fault_aircraft_env" / "data" / "ceiling"
KEEP = ("scenario", "survived", "termination", "score", "steps")


def ceiling_doc(results: dict) -> dict:
    """The stored ceiling from an evaluate results document with ``none`` and ``planner``."""
    pols = results["policies"]
    summary = {p: {k: pols[p]["summary"][k] for k in ("survival_rate", "score")} for p in ("none", "planner")}
    return {
        "suite": results["suite"],
        "suite_version": results["suite_version"],
        "physics_version": results["physics_version"],
        "commit": results["commit"],
        "command": results["command"],
        **summary,
        "planner_episodes": [{k: e[k] for k in KEEP} for e in pols["planner"]["episodes"]],
        "planner_wall_s": sum(e["wall_time_s"] for e in pols["planner"]["episodes"]),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", required=True, choices=SUITE_NAMES)
    ap.add_argument("--workers", default="auto", help="as evaluate.py's")
    ap.add_argument("--backend", default="process", choices=("process", "ray"))
    ap.add_argument("--address", default=None, help="--backend ray: the cluster")
    args = ap.parse_args(argv)
    command = "python scripts/ceiling.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    try:
        res = evaluate(
            args.suite,
            "none,planner",
            workers=args.workers,
            backend=args.backend,
            address=args.address,
            command=command,
        )
    except ValueError as exc:
        ap.error(str(exc))
    doc = ceiling_doc(res.to_json())
    OUT.mkdir(exist_ok=True)
    atomic_write_json(OUT / f"{args.suite}.json", doc)
    print(
        f"{args.suite} v{doc['suite_version']}: planner {doc['planner']['survival_rate']:.0%} survival, score "
        f"{doc['planner']['score']:.1f}; none {doc['none']['score']:.1f} -> {OUT / (args.suite + '.json')}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
