"""Each policy against one baseline, episode by episode: ``python scripts/versus_baseline.py
RESULTS.json [MORE.json ...] --baseline indi`` (``evaluate.py --json`` files of one suite).

The IQM and the probability of improvement say how a configuration compares on the whole;
this says where. Per policy flown (each run of a group on its own): the scenarios it loses
that the baseline survives and those it saves that the baseline loses, and the median score
difference from the baseline on the scenarios both survive; and, a crash scoring 0, the
scenarios where it scores more than ``MARGIN`` points above the baseline, more than that
below, and exactly the same (a residual agent whose correction is zero there flies as its
base to the bit): P(better) counts ties half, so these tell a tracking gain from a near-copy.
Then each scenario the baseline loses, with the policies that survive it, and the survival of
all of them together: what a configuration must reach to survive more than every policy in
the file. Last, the room above the baseline: on each scenario the best score of the other
policies (a crash scoring 0), its mean against the baseline's, the scenarios where it is
higher (and higher by more than ``MARGIN`` points), and its probability of improvement on
the baseline, ties counting half.
That best is an oracle, one policy per scenario chosen after the fact: it bounds what any one
policy in the files reaches, not what another might.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fault_aircraft_env.report import survival_text  # noqa: E402

MARGIN = 1.0  # score points of 100: the least gain counted as clear, so that near-ties are told apart


def compare(doc: dict, baseline: str) -> dict:
    """``{"policies": {name: (lost, saved, median difference or None)}, "margins": {name:
    {"above", "below", "equal"}: scenario counts}, "baseline_lost": {scenario: [policies
    surviving it]}, "union": survival of all policies together, "room": _room(...)}``."""
    flown = {name: {e["scenario"]: e for e in p["episodes"]} for name, p in doc["policies"].items()}
    base = flown[baseline]
    rows, margins = {}, {}
    for name, eps in flown.items():
        if name == baseline:
            continue
        both = [
            eps[s]["score"] - b["score"] for s, b in base.items() if s in eps and b["survived"] and eps[s]["survived"]
        ]
        lost = sorted(s for s, b in base.items() if s in eps and b["survived"] and not eps[s]["survived"])
        saved = sorted(s for s, b in base.items() if s in eps and not b["survived"] and eps[s]["survived"])
        rows[name] = (lost, saved, statistics.median(both) if both else None)
        diff = [_score(eps[s]) - _score(b) for s, b in base.items() if s in eps]
        margins[name] = {
            "above": sum(d > MARGIN for d in diff),
            "below": sum(d < -MARGIN for d in diff),
            "equal": sum(d == 0 for d in diff),
        }
    baseline_lost = {
        s: [name for name, eps in flown.items() if s in eps and eps[s]["survived"]]
        for s, b in sorted(base.items())
        if not b["survived"]
    }
    union = sum(any(eps.get(s, {}).get("survived", False) for eps in flown.values()) for s in base) / len(base)
    return {
        "policies": rows,
        "margins": margins,
        "baseline_lost": baseline_lost,
        "union": union,
        "room": _room(flown, baseline),
    }


def _score(e: dict) -> float:
    return float(e["score"]) if e["survived"] else 0.0


def _room(flown: dict[str, dict[str, dict]], baseline: str) -> dict | None:
    """The per-scenario best of the policies other than ``baseline`` against it, on the
    scenarios every policy flew; None when there is no other policy."""
    others = [eps for name, eps in flown.items() if name != baseline]
    common = [s for s in flown[baseline] if all(s in eps for eps in others)]
    if not others or not common:
        return None
    base = [_score(flown[baseline][s]) for s in common]
    best = [max(_score(eps[s]) for eps in others) for s in common]
    diff = [b - a for a, b in zip(base, best, strict=True)]
    n = len(common)
    return {
        "scenarios": n,
        "best_mean": statistics.fmean(best),
        "baseline_mean": statistics.fmean(base),
        "above": sum(d > 0 for d in diff),
        "above_margin": sum(d > MARGIN for d in diff),
        "p_better": (sum(d > 0 for d in diff) + 0.5 * sum(d == 0 for d in diff)) / n,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="versus_baseline.py", description=__doc__.splitlines()[0])
    ap.add_argument(
        "results",
        type=Path,
        nargs="+",
        help="evaluate.py --json files of one suite; a policy in several is taken from the first",
    )
    ap.add_argument("--baseline", required=True, help="a policy in the files (as evaluate.py names it)")
    args = ap.parse_args(argv)
    policies: dict = {}
    suite = None
    for path in args.results:
        if not path.is_file():
            ap.error(f"{path}: no such file")
        try:
            doc = json.loads(path.read_text())
            flown = doc["policies"]
            key = (doc.get("suite"), doc.get("suite_version"))
        except (ValueError, KeyError, TypeError, AttributeError):
            ap.error(f"{path}: not an evaluate.py --json file")
        if suite is not None and key != suite:
            ap.error(f"{path}: suite {key[0]} v{key[1]}, not {suite[0]} v{suite[1]} as {args.results[0]}")
        suite = key
        for name, p in flown.items():
            policies.setdefault(name, p)
    if args.baseline not in policies:
        names = " ".join(map(str, args.results))
        ap.error(f"--baseline {args.baseline!r}: not in {names}; they have {', '.join(policies)}")
    out = compare({"policies": policies}, args.baseline)
    print(
        f"against {args.baseline}: lost / saved scenarios, median score difference where both survive; "
        f"scenarios more than {MARGIN:g} above / below it, and equal (a crash scoring 0)"
    )
    for name, (lost, saved, median) in out["policies"].items():
        diff = "-" if median is None else f"{median:+.2f}"
        m = out["margins"][name]
        print(
            f"  {name}: lost {len(lost)} {lost}, saved {len(saved)} {saved}, median {diff}; "
            f"above {m['above']}, below {m['below']}, equal {m['equal']}"
        )
    print(f"scenarios {args.baseline} loses, and who survives them:")
    for s, who in out["baseline_lost"].items():
        print(f"  {s}: {', '.join(who) or 'none'}")
    print(f"survival of all policies together: {survival_text(out['union'])}")
    room = out["room"]
    if room is not None:
        print(
            f"the best of the others on each of {room['scenarios']} scenarios: mean {room['best_mean']:.1f} against "
            f"{room['baseline_mean']:.1f}, above {args.baseline} on {room['above']} (by more than {MARGIN:g} on "
            f"{room['above_margin']}), P(better than {args.baseline}) {room['p_better']:.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
