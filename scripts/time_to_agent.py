"""Time to an agent: ``python scripts/time_to_agent.py RUN [RUN ...]``.

For each run folder, the env steps and the wall time (``eval.csv``'s ``wall_s``, validation
included) at which validation survival first reaches 100 % and stays there to the end of
training; "never" if it does not. Runs older than the ``wall_s`` column give steps only. A
resumed run's time counts from its resume.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from fault_aircraft_env.agents.run_config import RunConfig


def time_to_agent(run: Path) -> tuple[int | None, float | None]:
    rows = list(csv.DictReader((run / "eval.csv").open()))
    first = None
    for k, row in enumerate(rows):
        if float(row["survival"]) < 1.0:
            first = None
        elif first is None:
            first = k
    if first is None:
        return None, None
    wall = rows[first].get("wall_s")
    return int(rows[first]["timesteps"]), (float(wall) if wall not in (None, "") else None)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="time_to_agent.py", description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run folders (each with eval.csv and config.json)")
    args = ap.parse_args(argv)
    for run in args.runs:
        if not (run / "eval.csv").is_file():
            ap.error(f"{run}: no eval.csv (a run folder made by train.py is expected)")
    for run in args.runs:
        cfg = RunConfig.read(run)
        steps, wall = time_to_agent(run)
        who = "? ? seed ?" if cfg is None else f"{cfg.lib} {cfg.algo} seed {cfg.seed}"
        what = "never" if steps is None else f"{steps} steps" + ("" if wall is None else f", {wall / 60:.1f} min")
        print(f"{run}: {who}: 100 % validation survival from {what}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
