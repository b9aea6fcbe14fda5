"""The final selection of a run's model: ``best/`` becomes the candidate that survives the most
of the task's whole validation suite, then scores the most.

During training the validation callback scores each model on the first ``--eval-scenarios``
of the validation suite. Ten scenarios tell a run that learns from one that does not, but
they cannot see a model that loses one scenario in a hundred, and such losses are what keep a
seed below 100 % of the default suite. So at the end of a run ``train.py --select-last K``
flies the last K scored models (kept as ``candidates/step_N/`` while the run trains) and the
running ``best/`` through all of the suite's scenarios (``validation`` 200, ``validation_hard``
and ``validation_damage`` 120) and keeps the winner as ``best/``. ``selection.csv`` lists
each candidate's result; the candidates' folders are removed.

``python -m fault_aircraft_env.agents.selection RUN --last K`` does the same for a finished run from its
``checkpoints/`` (a run trained with ``--checkpoint-freq``), so that runs from before the
selection, or run without it, can be given one.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fault_aircraft_env.atomic import atomic_write_csv
from fault_aircraft_env.baselines import PolicyError
from fault_aircraft_env.evaluation import run_suite, score_policy
from fault_aircraft_env.report import survival_text
from fault_aircraft_env.suites import load_suite

from .run_config import SCHEMA, RunConfig

__all__ = [
    "CANDIDATES",
    "SELECTION_FILE",
    "SELECT_LAST",
    "candidates_from",
    "main",
    "replace_best",
    "select_best",
    "select_pool",
    "select_run",
]

CANDIDATES = "candidates"
# train.py's default pool: the last five validated models, the last quarter of a million steps
# at the default --eval-freq, where the learning rate has nearly decayed and the models differ
# more in the rare scenarios they lose than in how they fly
SELECT_LAST = 5
SELECTION_FILE = "selection.csv"


def _step(folder: Path) -> int:
    return int(RunConfig.read(folder).timesteps_done or 0)


def candidates_from(folder: Path, last: int) -> list[Path]:
    """The ``last`` latest model folders ``step_N/`` in ``folder``, oldest first."""
    steps = sorted((p for p in Path(folder).glob("step_*") if (p / "model.zip").is_file()), key=_step)
    return steps[-last:] if last > 0 else []


def select_best(
    candidates: Sequence[Path], suite: str, env_kwargs: dict[str, Any] | None = None
) -> tuple[Path, list[dict[str, Any]]]:
    """Fly every candidate model folder through all of ``suite``'s scenarios; the winner (the
    most survived, then the highest score, then the latest) and a row per candidate."""
    from .policies import policy_for_spec

    if not candidates:
        raise PolicyError("select_best: no candidate model folders")
    doc = load_suite(suite)
    specs = [str(Path(c) / "model.zip") for c in candidates]
    results = run_suite(specs, doc, policy_for_spec, env_overrides=env_kwargs)
    rows = []
    for folder, spec in zip(candidates, specs, strict=True):
        summary = score_policy(results[spec])["summary"]
        rows.append(
            {
                "candidate": Path(folder).name,
                "timesteps": _step(Path(folder)),
                "survival": float(summary["survival_rate"]),
                "score": float(summary["score"]),
                "suite": suite,
                "suite_version": doc["version"],
                "scenarios": len(doc["scenarios"]),
            }
        )
    best = max(range(len(rows)), key=lambda i: (rows[i]["survival"], rows[i]["score"], rows[i]["timesteps"]))
    for i, row in enumerate(rows):
        row["chosen"] = i == best
    return Path(candidates[best]), rows


def replace_best(run_dir: Path, winner: Path, rows: list[dict[str, Any]], run: RunConfig) -> None:
    """``best/`` becomes a copy of ``winner`` (copied beside it first, then swapped in, so that
    a failure leaves the old ``best/`` whole), its config carrying ``run``'s (the finished run's)
    wall times and ``selection``; ``selection.csv`` records the rows."""
    run_dir = Path(run_dir)
    best, new, old = run_dir / "best", run_dir / "best.new", run_dir / "best.old"
    shutil.rmtree(new, ignore_errors=True)
    shutil.copytree(winner, new)
    cfg = RunConfig.read(new)
    if cfg is not None:
        chosen = next(r for r in rows if r["chosen"])
        cfg.replace(
            schema=SCHEMA,  # rewritten by this package, in its form
            interrupted=run.interrupted,
            train_wall_s=run.train_wall_s,
            train_wall_total_s=run.train_wall_total_s,
            selection={
                "suite": chosen["suite"],
                "suite_version": chosen["suite_version"],
                "candidates": [int(r["timesteps"]) for r in rows],
                "run_timesteps": run.timesteps_done,
            },
        ).write(new)
    if best.exists():
        best.rename(old)
    new.rename(best)
    shutil.rmtree(old, ignore_errors=True)
    atomic_write_csv(run_dir / SELECTION_FILE, rows)


def select_pool(run_dir: Path, folder: Path, last: int) -> list[Path]:
    """The candidates of ``run_dir``'s final selection: the ``last`` latest model folders in
    ``folder`` and the run's ``best/``, unless it holds one of their models."""
    pool = candidates_from(folder, last)
    best = Path(run_dir) / "best"
    if (best / "model.zip").is_file() and _step(best) not in {_step(p) for p in pool}:
        pool.append(best)
    if not pool:
        raise PolicyError(f"{run_dir}: no model folders step_N/ in {folder} and no best/ to select from")
    return pool


def select_run(run_dir: Path, folder: Path, last: int) -> list[dict[str, Any]]:
    """The final selection of a finished ``run_dir`` over :func:`select_pool`, on its task's
    validation suite with its validation env settings."""
    from .tasks import validation_setup

    run_dir = Path(run_dir)
    cfg = RunConfig.read(run_dir)
    if cfg is None:
        raise PolicyError(f"{run_dir}: not a run folder (no config.json)")
    pool = select_pool(run_dir, folder, last)
    suite, env_kwargs = validation_setup(cfg.task, cfg.env_kwargs, cfg.env_overrides)
    winner, rows = select_best(pool, suite, env_kwargs)
    replace_best(run_dir, winner, rows, cfg)
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m fault_aircraft_env.agents.selection",
        description="Choose a finished run's best/ from its last checkpoints and its best/, on the whole "
        "validation suite of its task (the final selection train.py --select-last makes).",
    )
    ap.add_argument("run", type=Path, nargs="+", help="run folders (train.py's, with checkpoints/)")
    ap.add_argument(
        "--last", type=int, default=SELECT_LAST, help=f"latest checkpoints that compete (default {SELECT_LAST})"
    )
    args = ap.parse_args(argv)
    if args.last < 1:
        ap.error(f"--last {args.last}: allowed is an integer >= 1")
    for run_dir in args.run:
        if not (run_dir / "config.json").is_file():
            ap.error(f"{run_dir}: not a run folder (no config.json)")
        if not candidates_from(run_dir / "checkpoints", args.last):
            ap.error(f"{run_dir}: no checkpoints/step_N/ (train with --checkpoint-freq)")
    for run_dir in args.run:
        try:
            rows = select_run(run_dir, run_dir / "checkpoints", args.last)
        except PolicyError as exc:
            print(f"python -m fault_aircraft_env.agents.selection: error: {exc}", file=sys.stderr)
            return 2
        for row in rows:
            mark = "*" if row["chosen"] else " "
            print(
                f"{mark} {run_dir.name}/{row['candidate']}: {row['timesteps']} steps, survival "
                f"{survival_text(row['survival'])}, score {row['score']:.1f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
