"""Survival and score per failure type, each configuration over all its seeds:
``python scripts/by_failure.py RESULTS.json`` (an ``evaluate.py --json`` file).

``evaluate.py`` prints its per-type rows for every policy it flew, a group's members one by
one; this prints one row per configuration (a ``NAME=GLOB`` group pooled over its runs, or a
single policy) and one column per failure type. ``--metric NAME`` prints the mean of one of
the episodes' metrics instead (``fault_aircraft_env.evaluation.METRICS``; over the episodes
where it is defined), with its 5th and 95th percentiles; ``--per-run`` gives each run of a
configuration its own row.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from fault_aircraft_env.evaluation import METRICS  # noqa: E402
from fault_aircraft_env.report import configuration_members, survival_text  # noqa: E402


def _episodes_by_type(doc: dict, per_run: bool = False) -> dict[str, dict[str, list[dict]]]:
    """configuration -> failure type -> its episodes, over all its runs (``per_run``: each
    policy of the file on its own)."""
    groups = {} if per_run else configuration_members(doc)
    grouped = {m for members in groups.values() for m in members}
    for name in doc["policies"]:
        if name not in grouped and name not in groups:
            groups[name] = [name]
    out: dict[str, dict[str, list[dict]]] = {}
    for name, members in groups.items():
        cells: dict[str, list[dict]] = {}
        for m in members:
            for e in doc["policies"][m]["episodes"]:
                cells.setdefault(str(e["failure_type"]), []).append(e)
        out[name] = dict(sorted(cells.items()))
    return out


def by_type(doc: dict, per_run: bool = False) -> dict[str, dict[str, tuple[float, float, int]]]:
    """configuration (or run, ``per_run``) -> failure type -> (survival, mean score, episodes)."""
    return {
        name: {
            t: (sum(bool(e["survived"]) for e in eps) / len(eps), sum(e["score"] for e in eps) / len(eps), len(eps))
            for t, eps in cells.items()
        }
        for name, cells in _episodes_by_type(doc, per_run).items()
    }


def metric_by_type(
    doc: dict, metric: str, per_run: bool = False
) -> dict[str, dict[str, tuple[float, float, float, int]]]:
    """configuration (or run, ``per_run``) -> failure type -> (mean, 5th and 95th percentile,
    episodes where the metric is finite) of an episode metric; a type with none finite is left out."""
    out: dict[str, dict[str, tuple[float, float, float, int]]] = {}
    for name, cells in _episodes_by_type(doc, per_run).items():
        row = {}
        for t, eps in cells.items():
            v = np.array([e.get(metric, np.nan) for e in eps], dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                row[t] = (float(v.mean()), float(np.percentile(v, 5)), float(np.percentile(v, 95)), int(v.size))
        out[name] = row
    return out


def _print_table(cells: dict[str, dict[str, str]], column: str) -> None:
    """A markdown table: a row per configuration, a column per failure type any of them flew
    (headed ``TYPE: column``), "-" where a row has no cell."""
    types = sorted({t for row in cells.values() for t in row})
    print("| configuration | " + " | ".join(f"{t}: {column}" for t in types) + " |")
    print("|" + "---|" * (1 + len(types)))
    for name, row in cells.items():
        print(f"| `{name}` | " + " | ".join(row.get(t, "-") for t in types) + " |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="by_failure.py", description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="an evaluate.py --json file")
    ap.add_argument("--metric", choices=METRICS, help="an episode metric's mean instead of survival and score")
    ap.add_argument("--per-run", action="store_true", help="a row for each run of a configuration, not one pooled")
    args = ap.parse_args(argv)
    if not args.results.is_file():
        ap.error(f"{args.results}: no such file")
    doc = json.loads(args.results.read_text())
    if args.metric:
        means = metric_by_type(doc, args.metric, args.per_run)
        if not any(means.values()):
            print(
                f"by_failure.py: no episode of {args.results} has a value of {args.metric} "
                "(a file written before the metric was recorded, or flights without failures)",
                file=sys.stderr,
            )
            return 2
        cells = {n: {t: "{:.2f} [{:.2f}, {:.2f}] ({})".format(*v) for t, v in row.items()} for n, row in means.items()}
        _print_table(cells, "mean [5 %, 95 %] (n)")
        return 0
    table = by_type(doc, args.per_run)
    _print_table(
        {n: {t: f"{survival_text(v[0])}, {v[1]:.1f}" for t, v in row.items()} for n, row in table.items()},
        "survival, score",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
