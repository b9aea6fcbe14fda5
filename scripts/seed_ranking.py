"""Does model selection on a validation suite pick the seeds that do best where it counts?
``python scripts/seed_ranking.py --group NAME=GLOB --validation validation_hard --test hard``.

Flies every seed of the group through both suites with ``evaluate.py`` (or reads the results
JSON of earlier runs with ``--validation-json`` and ``--test-json``) and prints each seed's
score on both, the share of seed pairs that the two suites order alike, Kendall's tau, and the
rank on the test suite of the seed the validation suite chooses. ``--by survival`` ranks by
survival instead, and also counts how many of the models that lose no validation scenario
lose no test scenario either: whether the validation suite can see the rare losses the final
selection of ``best/`` (agents/selection.py) is there to avoid.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fault_aircraft_env.agents.evaluation import evaluate  # noqa: E402


def _scores(path: Path, first: int | None = None, by: str = "score") -> dict[str, float]:
    """Each policy's mean score, or its survival rate (``by="survival"``), over the first
    ``first`` episodes (all without it)."""
    doc = json.loads(path.read_text())
    out = {}
    for name, p in doc["policies"].items():
        episodes = p["episodes"][:first]
        values = [float(e["survived"]) if by == "survival" else float(e["score"]) for e in episodes]
        out[name] = sum(values) / len(values)
    return out


def _fly(suite: str, group: str, workers: str, keep: Path) -> None:
    """Fly the group through ``suite`` and keep the results in ``keep``."""
    keep.write_text(json.dumps(evaluate(suite, group, workers=workers, baseline="").to_json()))


def agreement(a: dict[str, float], b: dict[str, float]) -> dict[str, float]:
    """Pairwise order agreement and Kendall's tau between two score maps over the same seeds."""
    from scipy.stats import kendalltau

    names = sorted(a)
    pairs = list(itertools.combinations(names, 2))
    alike = sum((a[x] - a[y]) * (b[x] - b[y]) > 0 for x, y in pairs)
    tau = kendalltau([a[n] for n in names], [b[n] for n in names]).statistic
    chosen = max(names, key=a.get)
    rank = sorted(names, key=b.get, reverse=True).index(chosen) + 1
    return {"pairs": len(pairs), "alike": alike, "tau": float(tau), "chosen": chosen, "chosen_rank_on_test": rank}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="seed_ranking.py", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--group",
        action="append",
        help="NAME=GLOB of the seeds' model files (evaluate.py's form); given again, the groups are pooled",
    )
    ap.add_argument("--by", choices=("score", "survival"), default="score", help="what ranks the seeds")
    ap.add_argument("--validation", default="validation_hard", help="the suite that chooses (default: validation_hard)")
    ap.add_argument("--test", default="hard", help="the suite that judges (default: hard)")
    ap.add_argument("--validation-json", type=Path, help="evaluate.py results of the validation suite, not flown again")
    ap.add_argument("--test-json", type=Path, help="evaluate.py results of the test suite, not flown again")
    ap.add_argument("--workers", default="auto")
    ap.add_argument(
        "--first",
        default=None,
        help="comma-separated sizes: also judge the validation suite's first N scenarios alone (e.g. 20,30,60)",
    )
    args = ap.parse_args(argv)
    try:
        sizes = [int(n) for n in args.first.split(",")] if args.first else []
    except ValueError:
        ap.error(f"--first {args.first!r}: allowed are positive integers, e.g. 20,30")
    if any(n < 1 for n in sizes):
        ap.error(f"--first {args.first!r}: allowed are positive integers")
    if not args.group and not (args.validation_json and args.test_json):
        ap.error("give --group, or both --validation-json and --test-json")
    with tempfile.TemporaryDirectory() as tmp:
        for which in ("validation", "test"):
            if getattr(args, f"{which}_json") is None:
                path = Path(tmp) / f"{which}.json"
                _fly(getattr(args, which), ",".join(args.group), args.workers, path)
                setattr(args, f"{which}_json", path)
        return _report(args, sizes)


def _report(args, sizes: list[int]) -> int:
    val = _scores(args.validation_json, by=args.by)
    test = _scores(args.test_json, by=args.by)
    if set(val) != set(test):
        raise SystemExit(f"seed_ranking.py: the two results hold different policies: {sorted(set(val) ^ set(test))}")
    print(f"{'seed':40s} {args.validation:>16s} {args.test:>10s}")
    for name in sorted(val):
        if args.by == "survival":
            print(f"{name:40s} {100 * val[name]:14.1f} % {100 * test[name]:8.1f} %")
        else:
            print(f"{name:40s} {val[name]:16.1f} {test[name]:10.1f}")
    r = agreement(val, test)
    print(
        f"pairs ordered alike: {r['alike']} of {r['pairs']}; Kendall's tau {r['tau']:.2f}; "
        f"the seed {args.validation} chooses ({r['chosen']}) ranks {r['chosen_rank_on_test']} of {len(val)} "
        f"on {args.test}"
    )
    for n in [*sizes, None]:
        part = val if n is None else _scores(args.validation_json, n, args.by)
        label = f"all of {args.validation}" if n is None else f"first {n} of {args.validation}"
        if n is not None:
            r = agreement(part, test)
            print(
                f"{label}: pairs ordered alike {r['alike']} of {r['pairs']}; tau {r['tau']:.2f}; "
                f"its choice ranks {r['chosen_rank_on_test']} of {len(val)} on {args.test}"
            )
        if args.by == "survival":
            clean = [name for name, v in part.items() if v == 1.0]
            held = sum(test[name] == 1.0 for name in clean)
            print(f"{label}: {len(clean)} of {len(val)} lose none; of them {held} lose none of {args.test}")
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:
        print("seed_ranking.py: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
