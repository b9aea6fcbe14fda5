"""The ceiling of a shipped suite: ``python scripts/ceiling.py --suite frontier``.

Flies ``none`` and the privileged ``planner`` through the suite (``--backend ray`` for large
ones, as evaluate.py's), and the deployable classical policies (or reads their results from
``--deployable FILE``, an evaluate.py ``--json`` of the same suite version), and writes
``fault_aircraft_env/data/ceiling/SUITE.json``: the summaries, per scenario the planner's
result beside the best deployable policy's, how far the planner is from the issue's aim
(it survives every scenario a deployable policy survives, and scores at least the best of
them on 90 % of the scenarios), the suite's and physics' versions, the command and the
commit. ``--keep DIR`` keeps the flights' whole results, and ``--planner-results FILE
--deployable FILE`` writes the stored figures again from kept results without flying.
evaluate.py and the leaderboard read it to put scores on the scale where ``none`` is
0 and the planner 100 (``fault_aircraft_env.ceiling``).
"""

from __future__ import annotations

import argparse
import json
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
DEPLOYABLE = "trim,lqr,lqr_soft_stab,sdre,indi,indi_prot,mpc,pca"


def best_deployable(results: dict) -> dict[str, dict]:
    """Per scenario, the best deployable policy's score, which policy it was, and whether any survived."""
    best: dict[str, dict] = {}
    for policy, res in results["policies"].items():
        if policy in ("none", "planner"):
            continue
        for e in res["episodes"]:
            b = best.setdefault(e["scenario"], {"score": -1.0, "policy": None, "survived": False})
            b["survived"] |= bool(e["survived"])
            if e["score"] > b["score"]:
                b.update(score=e["score"], policy=policy)
    return best


def ceiling_doc(results: dict, deployable: dict) -> dict:
    """The stored ceiling from an evaluate results document with ``none`` and ``planner``, and
    one with the deployable policies."""
    pols = results["policies"]
    summary = {p: {k: pols[p]["summary"][k] for k in ("survival_rate", "score")} for p in ("none", "planner")}
    best = best_deployable(deployable)
    single = max(
        (p for p in deployable["policies"] if p not in ("none", "planner")),
        key=lambda p: (
            deployable["policies"][p]["summary"]["survival_rate"],
            deployable["policies"][p]["summary"]["score"],
        ),
    )
    episodes = []
    for e in pols["planner"]["episodes"]:
        b = best[e["scenario"]]
        episodes.append(
            {k: e[k] for k in KEEP}
            | {"best_deployable": b["policy"], "best_deployable_score": b["score"]}
            | {"any_deployable_survived": b["survived"]}
        )
    missed = [e["scenario"] for e in episodes if e["any_deployable_survived"] and not e["survived"]]
    at_least = sum(e["score"] >= e["best_deployable_score"] for e in episodes)
    return {
        "suite": results["suite"],
        "suite_version": results["suite_version"],
        "physics_version": results["physics_version"],
        "commit": results["commit"],
        "command": results["command"],
        **summary,
        "deployable": {
            "policies": [p for p in deployable["policies"] if p not in ("none", "planner")],
            "best": {k: deployable["policies"][single]["summary"][k] for k in ("survival_rate", "score")}
            | {"policy": single},
            "survival_rate_any": sum(b["survived"] for b in best.values()) / len(best),
            "score_best_mean": sum(b["score"] for b in best.values()) / len(best),
            "commit": deployable["commit"],
            "command": deployable["command"],
        },
        "aim": {
            "survived_by_a_deployable_policy_lost_by_the_planner": missed,
            "planner_at_least_the_best_deployable_share": at_least / len(episodes),
        },
        "planner_episodes": episodes,
        "planner_wall_s": results["timing"]["episode_wall_time_s"]["planner"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", required=True, choices=SUITE_NAMES)
    ap.add_argument("--workers", default="auto", help="as evaluate.py's")
    ap.add_argument("--backend", default="process", choices=("process", "ray"))
    ap.add_argument("--address", default=None, help="--backend ray: the cluster")
    ap.add_argument("--deployable", type=Path, help=f"an evaluate.py --json of {DEPLOYABLE} on the suite")
    ap.add_argument("--keep", type=Path, help="a folder to keep the flights' whole results in (SUITE_*.json)")
    ap.add_argument(
        "--planner-results", type=Path, help="reduce this kept none,planner results file instead of flying them"
    )
    args = ap.parse_args(argv)
    if args.keep is not None and not args.keep.is_dir():
        ap.error(f"--keep {str(args.keep)!r}: allowed is an existing folder")
    deployable = None
    if args.deployable is not None:
        deployable = json.loads(args.deployable.read_text(encoding="utf-8"))
        if deployable.get("suite") != args.suite:
            ap.error(
                f"--deployable {str(args.deployable)!r} is of suite {deployable.get('suite')!r}, not {args.suite!r}"
            )
    command = "python scripts/ceiling.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    if args.planner_results is not None:  # the stored figures again, from flights already made
        results = json.loads(args.planner_results.read_text(encoding="utf-8"))
        if deployable is None or results.get("suite") != args.suite:
            ap.error("--planner-results needs --deployable, both of the suite")
        return _write(ap, args.suite, results, deployable)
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
    results = res.to_json()
    if args.keep is not None:
        res.write_results(json_path=args.keep / f"{args.suite}_planner.json")
    if deployable is None:
        flown = evaluate(args.suite, DEPLOYABLE, workers=args.workers, backend=args.backend, command=command)
        deployable = flown.to_json()
        if args.keep is not None:
            flown.write_results(json_path=args.keep / f"{args.suite}_deployable.json")
    return _write(ap, args.suite, results, deployable)


def _write(ap, suite: str, results: dict, deployable: dict) -> int:
    if deployable["suite_version"] != results["suite_version"]:
        ap.error(
            f"the deployable results are of {suite} v{deployable['suite_version']}, not v{results['suite_version']}"
        )
    doc = ceiling_doc(results, deployable)
    OUT.mkdir(exist_ok=True)
    atomic_write_json(OUT / f"{suite}.json", doc)
    print(
        f"{suite} v{doc['suite_version']}: planner {doc['planner']['survival_rate']:.0%} survival, score "
        f"{doc['planner']['score']:.1f}; none {doc['none']['score']:.1f} -> {OUT / (suite + '.json')}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
