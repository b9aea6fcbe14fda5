"""Survival and score per failure type, each configuration over all its seeds:
``python scripts/by_failure.py RESULTS.json`` (an ``evaluate.py --json`` file).

``evaluate.py`` prints its per-type rows for every policy it flew, a group's members one by
one; this prints one row per configuration (a ``NAME=GLOB`` group pooled over its runs, or a
single policy) and one column per failure type.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fault_aircraft_env.report import configuration_members, survival_text  # noqa: E402


def by_type(doc: dict) -> dict[str, dict[str, tuple[float, float, int]]]:
    """configuration -> failure type -> (survival, mean score, episodes)."""
    groups = configuration_members(doc)
    grouped = {m for members in groups.values() for m in members}
    for name in doc["policies"]:
        if name not in grouped and name not in groups:
            groups[name] = [name]
    out: dict[str, dict[str, tuple[float, float, int]]] = {}
    for name, members in groups.items():
        cells: dict[str, list[dict]] = {}
        for m in members:
            for e in doc["policies"][m]["episodes"]:
                cells.setdefault(str(e["failure_type"]), []).append(e)
        out[name] = {
            t: (sum(bool(e["survived"]) for e in eps) / len(eps), sum(e["score"] for e in eps) / len(eps), len(eps))
            for t, eps in sorted(cells.items())
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="by_failure.py", description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="an evaluate.py --json file")
    args = ap.parse_args(argv)
    if not args.results.is_file():
        ap.error(f"{args.results}: no such file")
    table = by_type(json.loads(args.results.read_text()))
    types = sorted({t for row in table.values() for t in row})
    print("| configuration | " + " | ".join(f"{t}: survival, score" for t in types) + " |")
    print("|" + "---|" * (1 + len(types)))
    for name, row in table.items():
        cells = [f"{survival_text(row[t][0])}, {row[t][1]:.1f}" if t in row else "-" for t in types]
        print(f"| `{name}` | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
