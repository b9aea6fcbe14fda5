"""Where a policy loses: ``python scripts/losses.py RESULTS.json --policy indi_prot``.

One line per lost episode of an ``evaluate.py --json`` file (its failure, the trim solver's
label, how long after the failure's onset it ended, and what ended it; for an elevator jam,
where the elevator stood against its trim when it jammed), then a summary: the
losses per failure type (a combined failure counts under each of its types), how many of
them ended within ``--within`` seconds of the onset, and how many are labelled unrecoverable.
Survival per failure type alone is ``scripts/by_failure.py``; this says which losses, and how
soon.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fault_aircraft_env.evaluation import failure_parts  # noqa: E402
from fault_aircraft_env.report import configuration_members  # noqa: E402
from fault_aircraft_env.task import TaskConfig  # noqa: E402

# the decision period of the env's defaults, which every shipped suite and held-out draw keeps
DT = TaskConfig().dt


def _label(f: dict[str, Any]) -> str:
    for key in ("angle_deg", "thrust_remaining"):
        if key in f:
            return f"{f['type']}({f[key]:g})"
    return str(f["type"])


def losses(episodes: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The lost episodes, each with its failure types, label and the time from onset to end."""
    out = []
    for e in episodes:
        if e["survived"]:
            continue
        parts = [f for f in failure_parts(e["failure"]) if f.get("type", "none") != "none"]
        onsets = [float(f["onset_s"]) for f in parts if "onset_s" in f]
        end = e["steps"] * DT
        out.append(
            {
                "scenario": e["scenario"],
                "failure": "+".join(_label(f) for f in parts) or "none",
                "types": sorted({str(f["type"]) for f in parts}),
                "recoverable": bool(e["recoverable"]),
                "after_onset_s": end - min(onsets) if onsets else None,
                "termination": e["termination"],
                "elevator_offset_deg": e.get("onset_elevator_offset_deg"),  # absent from older files
            }
        )
    return out


def summary(lost: Sequence[dict[str, Any]], within_s: float) -> list[str]:
    """Lines: the losses per failure type, with those ended within ``within_s`` of the onset,
    then the unrecoverable count and the terminations."""
    per_type: Counter[str] = Counter()
    soon: Counter[str] = Counter()
    for row in lost:
        for t in row["types"] or ["none"]:
            per_type[t] += 1
            if row["after_onset_s"] is not None and row["after_onset_s"] < within_s:
                soon[t] += 1
    lines = [f"{len(lost)} losses"]
    lines += [f"  {t}: {n} ({soon[t]} ended within {within_s:g} s of the onset)" for t, n in per_type.most_common()]
    lines.append(f"  labelled unrecoverable: {sum(not r['recoverable'] for r in lost)}")
    ends = Counter(r["termination"] for r in lost)
    lines.append("  ended by: " + (", ".join(f"{k} {v}" for k, v in ends.most_common()) or "-"))
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python scripts/losses.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("results", type=Path, help="an evaluate.py --json file")
    ap.add_argument(
        "--policy",
        action="append",
        help="a policy of the file, or a NAME=GLOB configuration's NAME for each of its runs "
        "(repeatable; default: every policy)",
    )
    ap.add_argument("--within", type=float, default=2.5, help="seconds after the onset that count as soon (2.5)")
    args = ap.parse_args(argv)
    if not args.within > 0:
        ap.error(f"--within {args.within!r}: allowed is a positive number of seconds")
    try:
        doc = json.loads(args.results.read_text(encoding="utf-8"))
        policies = doc["policies"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        ap.error(f"{str(args.results)!r} is not an evaluate.py --json file: {exc}")
    groups = configuration_members(doc)
    unknown = [n for n in args.policy or () if n not in policies and n not in groups]
    if unknown:
        known = ", ".join([*policies, *(f"{g} (a configuration)" for g in groups)])
        ap.error(f"--policy {', '.join(unknown)}: not in the file; it has {known}")
    names = [m for n in args.policy or list(policies) for m in (groups[n] if n not in policies else [n])]
    for name in names:
        lost = losses(policies[name]["episodes"])
        print(f"{name}:")
        for r in lost:
            t = "-" if r["after_onset_s"] is None else f"{r['after_onset_s']:.1f} s"
            label = "recoverable" if r["recoverable"] else "unrecoverable"
            jam = ""
            off = r["elevator_offset_deg"]
            if "elevator_jam" in r["types"] and off is not None and math.isfinite(off):
                jam = f"  (elevator {off:+.1f} deg of its trim at the onset)"
            print(f"  {r['scenario']}  {r['failure']}  {label}  ended {t} after onset by {r['termination']}{jam}")
        print("\n".join(summary(lost, args.within)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
