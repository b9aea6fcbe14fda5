"""The leaderboard: ``python scripts/leaderboard.py --readme README.md``.

Flies every entry through the thesis, default, hard and damage suites with ``evaluate.py``
(the same code path, seeds and metrics) and writes, atomically:

- ``OUT/leaderboard.json`` (every figure) and ``OUT/leaderboard.md`` (the full table; default
  OUT: ``docs/generated``, which the docs' Results page shows);
- ``docs/figures/leaderboard.png`` (interval estimates) and ``docs/figures/profiles_SUITE.png``
  (rliable's performance profiles);
- with ``--readme``, the short table (one row per method family) between the file's
  ``<!-- leaderboard:start -->`` and ``<!-- leaderboard:end -->`` lines.

Entries: the classical policies, each one run; every configuration of the model zoo
(``agents/zoo/manifest.json``) over all its seeds; and each ``--group NAME=GLOB``. Every row
gets the same statistics: rliable's stratified bootstrap over runs and scenarios (a
classical policy is a group of one run), 95 % intervals. Per suite:

- survival (the thesis suite as k/6 survived);
- the normalized score ``100 (mean - none) / (lqr - none)`` of the mean step-reward score
  (the D4RL habit: ``none`` is 0, ``lqr`` is 100, above 100 beats LQR), with its interval;
- the probability of improvement over ``lqr`` (P(score > LQR's) on a scenario, ties half).

The cost to train is the env steps each run took and its wall time (``config.json``), and the
package and physics versions it was trained on (a row learned on other physics than it is
flown on is marked). Rows are sorted by the hard suite's normalized score.
"""

from __future__ import annotations

import argparse
import glob
import io
import json
import math
import os
import shlex
import statistics
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fault_aircraft_env.agents.evaluation import evaluate  # noqa: E402
from fault_aircraft_env.agents.run_config import RunConfig  # noqa: E402
from fault_aircraft_env.atomic import atomic_write_files, atomic_write_text  # noqa: E402
from fault_aircraft_env.ceiling import ceiling  # noqa: E402
from fault_aircraft_env.physics import PHYSICS_VERSION, physics_of  # noqa: E402
from fault_aircraft_env.report import survival_text  # noqa: E402

SUITES = ("thesis", "default", "hard", "damage", "frontier")
CLASSICAL = ("none", "trim", "lqr", "lqr_soft_stab", "sdre", "indi", "indi_prot", "mpc")
README_CLASSICAL = ("none", "trim", "lqr", "indi", "indi_prot", "mpc")  # the short table's; the docs' has all
START, END = "<!-- leaderboard:start -->", "<!-- leaderboard:end -->"
REFERENCE = "lqr"


def _in_repo(path: str) -> str:
    """A path (or glob) of the repository's, relative to its root, as an absolute one."""
    return path if os.path.isabs(path) else str(ROOT / path)


def _zoo_groups() -> dict[str, str]:
    """``{NAME: glob}`` for each configuration of the zoo's manifest."""
    from fault_aircraft_env.agents import zoo

    if not zoo.MANIFEST.is_file():
        return {}
    return {name: f"agents/zoo/{name}/s*/model.zip" for name in zoo.load_manifest()["configs"]}


def _unlisted_zoo_configs() -> list[str]:
    """The documented configurations (``agents.zoo.CONFIGS``) the zoo's manifest lacks: the
    leaderboard's rows come from the manifest, so these would be silently missing."""
    from fault_aircraft_env.agents import zoo

    listed = zoo.load_manifest()["configs"] if zoo.MANIFEST.is_file() else {}
    return [name for name in zoo.CONFIGS if name not in listed]


def _run_config(model: str | Path) -> RunConfig | None:
    """The config of the run that saved ``model`` (``RUN/model.zip`` or ``RUN/best/model.zip``)."""
    p = Path(model)
    if not p.is_absolute():
        p = ROOT / p
    return RunConfig.read(p) or RunConfig.read(p.parent.parent)


def _cost(model_paths: list[str]) -> dict[str, Any]:
    """Env steps per run, the package versions the runs were trained on, and each run's wall
    time as train.py recorded it: the whole run's where it is known, else the last leg's (runs
    resumed before config.json kept a total). Runs often shared the machine, so a wall time is
    how a run went there, not a cost measured like a benchmark's."""
    cfgs = [_run_config(m) for m in model_paths]
    steps = [c.run_timesteps if c else None for c in cfgs]  # a best/ costs its whole run's
    mean_steps = None if not steps or None in steps else sum(steps) / len(steps)
    versions = sorted({str((c.package_version if c else None) or "?") for c in cfgs})
    physics = sorted({str((physics_of(c.physics_version, c.package_version) if c else None) or "?") for c in cfgs})
    return {
        "env_steps": mean_steps,
        "runs": len(cfgs),
        "package_version": ", ".join(versions),
        "physics_version": ", ".join(physics),
        "train_wall_s": [c.train_wall_s if c else None for c in cfgs],
        "train_wall_total_s": [c.train_wall_total_s if c else None for c in cfgs],
        "resumed": [bool(c and c.resumed_from) for c in cfgs],
    }


def _as_typed(spec: str) -> str:
    """A policy spec as a reader types it at the repository's root: a glob inside the
    repository relative to it, so that the recorded command runs in any clone."""
    name, sep, path = spec.partition("=")
    if sep and os.path.isabs(path) and Path(path).is_relative_to(ROOT):
        return f"{name}={Path(path).relative_to(ROOT)}"
    return spec


def _score_suite(suite: str, entries: dict[str, str], workers: str, episodes: int | None) -> dict:
    policies = ",".join(entries.values())
    typed = ",".join(_as_typed(spec) for spec in entries.values())
    # baseline "": the statistics are this script's, below
    argv = ["--suite", suite, "--policy", typed, "--workers", str(workers), "--baseline", ""]
    if episodes is not None:
        argv += ["--episodes", str(episodes)]
    command = "python evaluate.py " + shlex.join(argv)  # the same flights, from the repository's root
    result = evaluate(suite, policies, workers=workers, baseline="", episodes=episodes, command=command)
    return result.to_json()


def _members(res: dict, name: str, spec: str) -> list[str]:
    if "=" in spec:
        return res["configurations"][name]["members"]
    return [spec]


def suite_cells(
    res: dict, entries: dict[str, str], reps: int, matrices_out: dict | None = None
) -> dict[str, dict[str, Any]]:
    """Every entry's figures on one suite: the same statistics for every row. ``matrices_out``
    receives the (runs x scenarios) score matrices."""
    import numpy as np

    from fault_aircraft_env.statistics import configuration_statistics, probability_of_improvement, score_matrix

    episodes = {
        name: [res["policies"][m]["episodes"] for m in _members(res, name, spec)] for name, spec in entries.items()
    }
    matrices = {name: score_matrix(runs) for name, runs in episodes.items()}
    if matrices_out is not None:
        matrices_out.update(matrices)
    stats = configuration_statistics(matrices, baseline=None, reps=reps)
    top = ceiling(res["suite"], res["suite_version"])
    # the scale: none at 0 and the suite's ceiling (the privileged planner's stored score) at 100,
    # or LQR at 100 where the suite has no stored ceiling
    lo_ref = stats["none"]["mean"]
    hi_ref = top["planner"]["score"] if top is not None else stats[REFERENCE]["mean"]
    span = hi_ref - lo_ref

    def norm(x: float | None) -> float | None:
        if x is None or not math.isfinite(x) or abs(span) < 1e-9:
            return None
        return 100.0 * (x - lo_ref) / span

    out = {}
    for name, runs in episodes.items():
        rows = [r for run in runs for r in run]
        survived = sum(bool(r["survived"]) for r in rows)
        s = stats[name]
        lo, hi = s["mean_ci95"]
        out[name] = {
            "survival": survived / len(rows),
            "survived": survived / len(runs),  # per run, for the thesis' k/6
            "scenarios": len(runs[0]),
            "score": s["mean"],
            "score_ci95": [lo, hi],
            "normalized": norm(s["mean"]),
            "normalized_ci95": [norm(lo), norm(hi)],
            "normalized_to": "planner" if top is not None else REFERENCE,
            "gap_to_ceiling": None if top is None or norm(s["mean"]) is None else 100.0 - norm(s["mean"]),
            "iqm": s["iqm"],
            "p_improvement_over_lqr": None
            if name == REFERENCE
            else probability_of_improvement(matrices[name], matrices[REFERENCE]),
            "action_rate": float(np.mean([r["action_rate"] for r in rows])),
        }
    return out


def build(
    groups: dict[str, str],
    workers: str,
    reps: int,
    suites=SUITES,
    episodes: int | None = None,
    matrices: dict[str, dict] | None = None,
) -> dict:
    groups = _zoo_groups() | groups
    entries = {name: name for name in CLASSICAL} | {name: f"{name}={_in_repo(g)}" for name, g in groups.items()}
    rows: dict[str, dict[str, Any]] = {name: {"suites": {}} for name in entries}
    for name in CLASSICAL:
        rows[name]["cost"] = None
    for name, g in groups.items():
        rows[name]["cost"] = _cost(sorted(glob.glob(_in_repo(g))))
        rows[name]["config"] = _config_facts(sorted(glob.glob(_in_repo(g))))
    commands, versions = {}, {}
    for suite in suites:
        res = _score_suite(suite, entries, workers, episodes)
        commands[suite] = res["command"]
        versions[suite] = res["suite_version"]
        held: dict = {}
        for name, cell in suite_cells(res, entries, reps, held).items():
            rows[name]["suites"][suite] = cell
        if matrices is not None:
            matrices[suite] = held
    key = "hard" if "hard" in suites else suites[0]
    order = sorted(rows, key=lambda n: -_value(rows[n]["suites"][key]["normalized"]))
    return {
        "rows": {n: rows[n] for n in order},
        "groups": groups,
        "suites": list(suites),
        "commands": commands,
        "suite_versions": versions,
        "physics_version": PHYSICS_VERSION,
        "reference": REFERENCE,
        "bootstrap_reps": reps,
    }


def _value(x: float | None) -> float:
    """A normalized score for sorting: a missing one sorts last (0 is a score, not a missing one)."""
    return -math.inf if x is None else x


def _config_facts(models: list[str]) -> dict[str, Any]:
    cfg = _run_config(models[0]) if models else None
    if cfg is None:
        return {"algo": None, "residual": None, "task": "default"}
    return {"algo": cfg.algo, "residual": cfg.residual, "task": cfg.task}


def _interval(ci) -> str:
    lo, hi = ci
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return ""
    return f" [{lo:.0f}, {hi:.0f}]"


def _suite_cell(suite: str, c: dict[str, Any]) -> str:
    if suite == "thesis":
        k = c["survived"]
        return f"{k:.0f}/{c['scenarios']}" if float(k).is_integer() else f"{k:.1f}/{c['scenarios']}"
    norm = "-" if c["normalized"] is None else f"{c['normalized']:.0f}{_interval(c['normalized_ci95'])}"
    return f"{survival_text(c['survival'])}, {norm}"


def _scale(board: dict, suite: str) -> str:
    """What the suite's normalized scores put at 100: "planner" or "lqr" (boards before the ceiling: lqr)."""
    cells = [row["suites"][suite] for row in board["rows"].values() if suite in row["suites"]]
    return cells[0].get("normalized_to", REFERENCE) if cells else REFERENCE


def _gap(c: dict[str, Any]) -> str:
    g = c.get("gap_to_ceiling")
    return "-" if g is None else f"{g:.0f}"


def _poi(c: dict[str, Any]) -> str:
    p = c.get("p_improvement_over_lqr")
    return "-" if p is None else f"{p:.2f}"


def _steps(row: dict[str, Any]) -> str:
    cost = row.get("cost")
    if not cost or cost["env_steps"] is None:
        return "-"
    return f"{cost['env_steps'] / 1e6:.2g}M x {cost['runs']}"


def _wall(row: dict[str, Any]) -> str:
    """The median run's wall time in minutes; a dagger where some run's first leg is unknown."""
    cost = row.get("cost") or {}
    last = cost.get("train_wall_s") or []
    total = cost.get("train_wall_total_s") or [None] * len(last)
    resumed = cost.get("resumed") or [False] * len(last)
    walls = [t if t is not None else w for t, w in zip(total, last, strict=True)]
    if not walls or None in walls:
        return "-"
    partial = any(r and t is None for r, t in zip(resumed, total, strict=True))
    return f"{statistics.median(walls) / 60:.0f} min" + (" †" if partial else "")


def readme_rows(board: dict) -> list[str]:
    """One row per method family: the short table's classical policies, every plain learned
    configuration, and each algorithm's best residual configuration on the hard suite."""
    key = "hard" if "hard" in board["suites"] else board["suites"][0]
    names = [n for n in board["rows"] if n in README_CLASSICAL]
    best: dict[str, str] = {}
    for name, row in board["rows"].items():
        facts = row.get("config")
        if not facts:
            continue
        if not facts["residual"]:
            names.append(name)
            continue
        algo = facts["algo"]
        score = _value(row["suites"][key]["normalized"])
        if algo not in best or score > _value(board["rows"][best[algo]]["suites"][key]["normalized"]):
            best[algo] = name
    names += best.values()
    return [n for n in board["rows"] if n in names]  # in the board's order (by the hard suite)


def _physics(cost: dict[str, Any] | None) -> str:
    """The physics a row was trained on, marked * where it is not the physics it is flown on."""
    if cost is None:
        return PHYSICS_VERSION
    trained = cost.get("physics_version", "?")
    return trained if trained == PHYSICS_VERSION else f"{trained} *"


def table(board: dict, names: list[str] | None = None) -> str:
    suites = board["suites"]
    names = list(board["rows"]) if names is None else names
    head = ["policy"]
    for s in suites:
        head.append("thesis: survived" if s == "thesis" else f"{s}: survival, normalized score")
    ceilinged = [s for s in suites if s != "thesis" and _scale(board, s) == "planner"]
    head += [f"{s}: gap to ceiling" for s in ceilinged]
    head += [f"{s}: P(better than LQR)" for s in suites if s in ("hard", "damage")]
    rate_suite = "default" if "default" in suites else suites[0]
    head += ["env steps x runs", "wall time per run", "trained on: package", "physics", f"`|da|`, {rate_suite}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name in names:
        row = board["rows"][name]
        cells = [f"`{name}`"] + [_suite_cell(s, row["suites"][s]) for s in suites]
        cells += [_gap(row["suites"][s]) for s in ceilinged]
        cells += [_poi(row["suites"][s]) for s in suites if s in ("hard", "damage")]
        cost = row.get("cost")
        cells += [_steps(row), _wall(row), cost["package_version"] if cost else "-", _physics(cost)]
        cells.append(f"{row['suites'][rate_suite]['action_rate']:.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    scales = {s: _scale(board, s) for s in suites if s != "thesis"}
    on_planner = [s for s, v in scales.items() if v == "planner"]
    on_lqr = [s for s, v in scales.items() if v != "planner"]
    scale_text = (f"`100 (mean - none) / (planner - none)` on {', '.join(on_planner)} " if on_planner else "") + (
        f"{'and ' if on_planner else ''}`100 (mean - none) / (lqr - none)` on {', '.join(on_lqr)} " if on_lqr else ""
    )
    planner_text = (
        "(planner: the privileged planner's stored score, docs/frontier.md; gap to ceiling: 100 minus it) "
        if on_planner
        else ""
    )
    foot = (
        f"\nSurvival, then the normalized score {scale_text}{planner_text}of the mean score "
        "(100 x mean step reward, crashes 0) with its 95 % stratified-bootstrap interval over runs and "
        f"scenarios ({board.get('bootstrap_reps', 2000)} replicates; a classical policy is one run). "
        "P(better than LQR): the probability that the policy scores above LQR on a scenario. "
        "Wall time per run: the median run's, as train.py recorded it (the zoo's on the 2-core "
        "development machine, often beside other runs; † the last leg of a resumed run, its first unrecorded). "
        f"Every row is flown on physics {PHYSICS_VERSION}; a learned row's physics is the one it was trained on, and "
        "one marked * learned on other physics than it is scored on, so its rank is not a like-for-like one "
        "(docs/zoo.md). "
        "`|da|`: mean command change per step and channel. Suite versions: "
        + ", ".join(f"{s} v{v}" for s, v in board["suite_versions"].items())
        + ".\n"
    )
    return "\n".join(lines) + "\n" + foot


def figure(board: dict) -> bytes:
    """Interval estimates of the normalized score, one panel per suite."""
    import matplotlib.figure
    import numpy as np

    names, suites = list(board["rows"]), [s for s in board["suites"] if s != "thesis"] or board["suites"]
    fig = matplotlib.figure.Figure(figsize=(4.2 * len(suites), 0.42 * len(names) + 1.5))
    axes = fig.subplots(1, len(suites), sharey=True, squeeze=False)[0]
    y = np.arange(len(names))
    for ax, suite in zip(axes, suites, strict=True):
        cells = [board["rows"][n]["suites"][suite] for n in names]
        val = np.array([np.nan if c["normalized"] is None else c["normalized"] for c in cells], dtype=float)
        lo = np.array([np.nan if c["normalized_ci95"][0] is None else c["normalized_ci95"][0] for c in cells])
        hi = np.array([np.nan if c["normalized_ci95"][1] is None else c["normalized_ci95"][1] for c in cells])
        err = np.nan_to_num(np.vstack([val - lo, hi - val]))
        colours = ["0.6" if n in CLASSICAL else "tab:blue" for n in names]
        for k, colour in enumerate(colours):
            ax.errorbar(np.nan_to_num(val[k]), y[k], xerr=err[:, k : k + 1], fmt="o", color=colour, capsize=3)
        ax.axvline(100.0, color="0.8", lw=1, zorder=0)
        ax.set_title(f"{suite} suite")
        ax.set_xlabel("normalized score (none 0, LQR 100)")
    axes[0].set_yticks(y, names)
    axes[0].invert_yaxis()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def replace_block(text: str, md: str, start: str = START, end: str = END) -> str:
    """``text`` with the lines between its ``start`` and ``end`` markers replaced by ``md``."""
    before, rest = text.split(start)
    _, after = rest.split(end)
    return before + start + "\n" + md + end + after


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="leaderboard.py", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs/generated", help="folder for the JSON and the full table")
    ap.add_argument("--readme", type=Path, default=None, help="rewrite the leaderboard block of this README")
    ap.add_argument("--group", action="append", default=[], metavar="NAME=GLOB", help="a multi-seed configuration")
    ap.add_argument("--workers", default="auto", help="evaluate.py --workers (default: auto)")
    ap.add_argument(
        "--bootstrap-reps",
        type=int,
        default=2000,
        help="bootstrap replicates of the intervals and the profiles' bands (default: 2000)",
    )
    ap.add_argument("--suites", default=",".join(SUITES), help=f"comma-separated (default: {','.join(SUITES)})")
    ap.add_argument("--episodes", type=int, default=None, help="only the first N scenarios of each suite")
    args = ap.parse_args(argv)
    groups = {}
    for g in args.group:
        name, sep, pattern = g.partition("=")
        if not sep or not name or not glob.glob(pattern):
            ap.error(f"--group {g!r}: expected NAME=GLOB with a glob that matches model files")
        groups[name] = os.path.abspath(pattern)  # relative to where the user is, not to the repository
    if args.out.exists() and not args.out.is_dir():
        ap.error(f"--out {str(args.out)!r} is a file; allowed is a folder (it is created if missing)")
    suites = tuple(args.suites.split(","))
    bad = [x for x in suites if x not in SUITES]
    if bad:
        ap.error(f"--suites {args.suites!r}: unknown {bad}; allowed {', '.join(SUITES)}")
    if args.episodes is not None and args.episodes < 1:
        ap.error(f"--episodes {args.episodes}: allowed is an integer >= 1")
    if args.bootstrap_reps < 1:
        ap.error(f"--bootstrap-reps {args.bootstrap_reps}: allowed is an integer >= 1")
    if args.readme is not None and (args.episodes is not None or suites != SUITES):
        ap.error("--readme takes the full leaderboard: every suite, every scenario (no --suites or --episodes)")
    if args.readme is not None:
        if not args.readme.is_file():
            ap.error(f"--readme {args.readme}: no such file")
        text = args.readme.read_text(encoding="utf-8")
        if text.count(START) != 1 or text.count(END) != 1:
            ap.error(f"--readme {args.readme}: needs one {START} and one {END} line")
    unlisted = _unlisted_zoo_configs()
    if unlisted:
        names = " ".join(unlisted)
        ap.error(
            f"zoo configurations {', '.join(unlisted)} are documented (agents.zoo.CONFIGS) but not in the "
            "manifest, so their rows would be missing: run "
            f"python -m fault_aircraft_env.agents.zoo --select {names} first"
        )
    matrices: dict[str, dict] = {}
    board = build(groups, args.workers, args.bootstrap_reps, suites, args.episodes, matrices)
    md = table(board)
    figures = args.readme.parent / "docs/figures" if args.readme is not None else args.out
    files: dict[Path, Any] = {
        args.out / "leaderboard.json": json.dumps(board, indent=2) + "\n",
        args.out / "leaderboard.md": md,
        figures / "leaderboard.png": figure(board),
    }
    atomic_write_files(files)
    from fault_aircraft_env.report import plot_performance_profiles

    for suite in ("hard", "damage"):
        if suite in matrices:
            names = readme_rows(board)
            scores = {n: matrices[suite][n] for n in names}
            plot_performance_profiles(figures / f"profiles_{suite}.png", scores, reps=args.bootstrap_reps)
            files[figures / f"profiles_{suite}.png"] = None
    if args.readme is not None:  # read again: the README may have been edited while the suites flew
        current = args.readme.read_text(encoding="utf-8")
        if current.count(START) != 1 or current.count(END) != 1:
            raise SystemExit(f"leaderboard: {args.readme} lost its {START} / {END} lines while the suites flew")
        atomic_write_text(args.readme, replace_block(current, table(board, readme_rows(board))))
    print(md)
    print(f"wrote {', '.join(str(p) for p in files)}" + (f" and {args.readme}" if args.readme else ""))
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:  # every file is written at the end, atomically: none was touched
        print("leaderboard.py: interrupted; nothing was written", file=sys.stderr)
        raise SystemExit(130) from None
