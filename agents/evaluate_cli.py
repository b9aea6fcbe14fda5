"""The ``evaluate.py`` command: argument parsing and output, all logic imported."""

from __future__ import annotations

import argparse
import functools
import glob
import json
import os
import platform
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from baselines import PolicyError
from fault_aircraft_env import __version__
from fault_aircraft_env.atomic import atomic_write_files, atomic_write_json
from fault_aircraft_env.evaluation import check_ray_address, run_suite, score_policy
from fault_aircraft_env.failures import FailureError, parse_failures
from fault_aircraft_env.params import ParamsError
from fault_aircraft_env.provenance import git_commit
from fault_aircraft_env.report import csv_text, format_table, json_safe, plot_histories, plot_summary
from fault_aircraft_env.suites import (
    EVAL_SEED_MIN,
    SEED_LIMIT,
    SUITE_NAMES,
    THESIS_INIT,
    SuiteError,
    load_suite,
    recoverable,
)

from .policies import check_policy_spec, make_policy

__all__ = ["build_parser", "main", "results"]

CLASSICAL = "none,trim,lqr,sdre"
# rough cost per aircraft-step, s, on this project's 2-core machines: the batched policies are
# cheap; SDRE solves a Riccati equation per aircraft and step
STEP_COST_S = {"sdre": 3e-4}
DEFAULT_STEP_COST_S = 2e-5
AUTO_PARALLEL_S = 20.0


def _auto_workers(specs: list[str], n_scenarios: int, episode_steps: int) -> int:
    """One process for short runs (a pool costs seconds to start); one per core for long ones."""
    est = n_scenarios * episode_steps * sum(STEP_COST_S.get(s, DEFAULT_STEP_COST_S) for s in specs)
    return max(1, len(os.sched_getaffinity(0))) if est > AUTO_PARALLEL_S else 1


def build_parser() -> argparse.ArgumentParser:
    # prog: the name it was run by (evaluate.py, or the fae-evaluate console script)
    ap = argparse.ArgumentParser(description="Score policies on a FaultAircraft-v0 suite.")
    ap.add_argument(
        "--policy",
        default=CLASSICAL,
        help=f"comma-separated: none, trim, lqr, sdre, paths to trained SB3 model .zip, or NAME=GLOB: every run the "
        "glob matches (e.g. 'sac=runs/sac_*/best/model.zip', one per seed) scored as one configuration, with IQM, "
        f"mean and probability of improvement over --baseline (default {CLASSICAL})",
    )
    ap.add_argument(
        "--baseline",
        default=None,
        help="the policy groups are compared with (probability of improvement; '' for none, which is much "
        "faster); it must be one of --policy (default: lqr when --policy has it, else none)",
    )
    ap.add_argument("--bootstrap-reps", type=int, default=2000, help="bootstrap replicates of the group intervals")
    ap.add_argument("--algo", default=None, help="algorithm of a model .zip when its run folder has no config.json")
    ap.add_argument("--suite", default="default", help=f"{', '.join(SUITE_NAMES)}, or a suite JSON file")
    ap.add_argument(
        "--failure",
        default=None,
        help='one ad-hoc scenario instead of a suite, e.g. \'{"type": "rudder_jam", "angle_deg": -4, '
        '"onset_s": 10}\' (at 4000 m, Mach 0.5)',
    )
    ap.add_argument("--episodes", type=int, default=None, help="only the first N scenarios of the suite")
    ap.add_argument(
        "--seed",
        type=_seed,
        default=None,
        help="re-seed scenario i with SEED + i (turbulence and noise draws; failure and start are kept)",
    )
    ap.add_argument(
        "--workers",
        default="auto",
        help="processes (same results for any number); auto: one per core when the run would take "
        f"more than {AUTO_PARALLEL_S:.0f} s in one (SDRE's per-aircraft Riccati solves), else one",
    )
    ap.add_argument(
        "--backend",
        choices=["process", "ray"],
        default="process",
        help="process: --workers local processes; ray: Ray tasks on a local instance or the --address cluster",
    )
    ap.add_argument("--address", default=None, help="Ray cluster for --backend ray (default: RAY_ADDRESS, else local)")
    ap.add_argument("--out", type=Path, default=None, help="folder for results.json, episodes.csv and plots")
    ap.add_argument("--json", type=Path, default=None, help="write the results JSON here too")
    ap.add_argument("--plots", action="store_true", help="time-history and summary PNGs (needs --out)")
    ap.add_argument("--plot-scenarios", type=int, default=12, help="time histories for this many scenarios")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 0 <= v < SEED_LIMIT:
        raise argparse.ArgumentTypeError(f"{v} is outside [0, 2**32); seeds are non-negative 32-bit integers")
    return v


def _check_outputs(out: Path | None, json_path: Path | None) -> None:
    """Refuse an unusable --out or --json before anything flies (a run that fails to save
    at the end loses all its work)."""
    for path, want_dir, flag in ((out, True, "--out"), (json_path, False, "--json")):
        if path is None:
            continue
        if path.exists() and path.is_dir() != want_dir:
            kind = "a folder" if want_dir else "a file path"
            raise ValueError(f"{flag} {str(path)!r} is {'a file' if want_dir else 'a folder'}; allowed is {kind}")
        parent = path if want_dir else path.parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
            raise ValueError(f"{flag} {str(path)!r} cannot be written: {str(parent)!r} is not a writable folder")


def _adhoc_suite(text: str, seed: int | None) -> dict:
    try:
        failure = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FailureError(f"--failure is not valid JSON ({exc.msg} at column {exc.colno}): {text!r}") from None
    if not isinstance(failure, dict | list) or not failure:
        raise FailureError(
            f'--failure {text!r}: allowed is a failure object, e.g. {{"type": "rudder_jam", "angle_deg": 2}}, '
            'or a list of them ({"type": "none"} for no failure)'
        )
    parse_failures(failure)
    ok, _ = recoverable(failure, THESIS_INIT)
    return {
        "name": "adhoc",
        "version": 0,
        "env_kwargs": {},
        "scenarios": [
            {
                "id": "adhoc",
                "failure": failure,
                "initial": dict(THESIS_INIT),
                "seed": EVAL_SEED_MIN if seed is None else seed,
                "recoverable": ok,
            }
        ],
    }


def _kernels_uncompiled() -> bool:
    """True where numba has not cached the task kernel yet (a fresh clone or install): the first
    run then spends its first half minute compiling, and says so."""
    import fault_aircraft_env

    cache = Path(fault_aircraft_env.__file__).parent / "__pycache__"
    return not any(cache.glob("task.*.nbi"))


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    argv_list = list(sys.argv[1:] if argv is None else argv)
    if args.workers != "auto":
        try:
            args.workers = int(args.workers)
        except ValueError:
            ap.error(f"--workers {args.workers!r}: allowed is auto or an integer >= 1")
        if args.workers < 1:
            ap.error(f"--workers {args.workers} must be >= 1 (or auto)")
    if args.bootstrap_reps < 10:
        ap.error(f"--bootstrap-reps {args.bootstrap_reps} must be >= 10")
    if args.episodes is not None and args.episodes < 1:
        ap.error(f"--episodes {args.episodes} must be >= 1")
    if args.plots and args.out is None:
        ap.error("--plots needs --out DIR")
    if args.plot_scenarios < 0:
        ap.error(f"--plot-scenarios {args.plot_scenarios}: allowed is an integer >= 0")
    items = [s.strip() for s in args.policy.split(",") if s.strip()]
    if not items:
        ap.error("--policy is empty")
    groups: dict[str, list[str]] = {}
    for item in items:
        if "=" in item:
            name, pattern = item.split("=", 1)
            members = sorted(glob.glob(pattern))
            if not name or not members:
                ap.error(f"--policy {item!r}: NAME=GLOB needs a name and a glob that matches model files")
            groups[name] = members
        else:
            groups[item] = [item]
    if args.baseline is None:
        args.baseline = "lqr" if "lqr" in groups else ""
    elif args.baseline and args.baseline not in groups:
        ap.error(f"--baseline {args.baseline!r} is not one of --policy ({', '.join(groups)}); name one of them, or ''")
    specs = list(dict.fromkeys(m for members in groups.values() for m in members))
    try:
        _check_outputs(args.out, args.json)
        if args.backend == "ray":  # a dead address fails now, not after minutes of Ray's retries
            check_ray_address(args.address or os.environ.get("RAY_ADDRESS"))
        for s in specs:
            check_policy_spec(s, args.algo)
        if args.failure is not None:
            suite = _adhoc_suite(args.failure, args.seed)
        else:
            suite = load_suite(args.suite)
            if args.seed is not None:
                n = len(suite["scenarios"])
                if args.seed + n > SEED_LIMIT:
                    raise ValueError(f"--seed {args.seed}: seed + {n} scenarios must stay below 2**32")
                for i, sc in enumerate(suite["scenarios"]):
                    sc["seed"] = args.seed + i
    except (PolicyError, SuiteError, FailureError, ParamsError, ValueError) as exc:
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2
    n_sc = len(suite["scenarios"][: args.episodes])
    if not args.no_progress and _kernels_uncompiled():
        print(
            f"{ap.prog}: compiling the flight model's kernels (numba, once: they are cached for later runs)...",
            file=sys.stderr,
        )
    total = n_sc * len(specs)
    if args.workers == "auto":
        from fault_aircraft_env.task import TaskConfig

        steps = TaskConfig.from_kwargs(suite.get("env_kwargs", {})).episode_steps
        args.workers = _auto_workers(specs, n_sc, steps)
    bar = None
    if not args.no_progress and sys.stderr.isatty():
        from tqdm import tqdm

        # one bar over every episode; run_suite hands work out policy after policy within each
        # chunk of scenarios, so the rate so far is a fair sample and the estimate holds
        bar = tqdm(total=total, desc=f"{suite['name']}", unit="ep")
    t0 = time.perf_counter()
    done = dict.fromkeys(specs, 0)

    def progress(spec: str, n: int) -> None:
        done[spec] += n
        if bar is not None:
            bar.update(n)
        elif not args.no_progress and done[spec] == n_sc:  # off a terminal: a line per policy
            # policies fly interleaved, chunk by chunk: the clock says when this one finished, not its own time
            done_at = time.perf_counter() - t0
            print(f"{ap.prog}: {spec}: {n_sc} episodes flown, done {done_at:.1f} s into the run", file=sys.stderr)

    factory = functools.partial(make_policy, algo=args.algo)
    try:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(1):  # small matrices: BLAS threads only contend (workers pin their own)
            episodes = run_suite(
                specs,
                suite,
                factory,
                workers=args.workers,
                episodes=args.episodes,
                history_for=args.plot_scenarios if args.plots else 0,
                progress=progress,
                backend=args.backend,
                address=args.address,
            )
    except (PolicyError, ValueError) as exc:
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{ap.prog}: interrupted; nothing was written", file=sys.stderr)
        return 130
    finally:
        if bar:
            bar.close()
    wall = time.perf_counter() - t0
    scored = {p: score_policy(rows) for p, rows in episodes.items()}
    print(
        f"suite {suite['name']} v{suite['version']}: {n_sc} scenarios x {len(specs)} policies, "
        f"{wall:.1f} s with " + ("Ray" if args.backend == "ray" else f"{args.workers} worker(s)")
    )
    print(format_table(scored))
    print(
        "score: 100 x mean step reward over the episode, crashes 0; +- is the 95 % t-interval half-width; "
        "|da|: mean command change per step and channel (-1..1 units)"
    )
    configurations = None
    if any(len(m) > 1 or m != [name] for name, m in groups.items()):  # a NAME=GLOB group: over seeds too
        from .statistics import configuration_statistics, score_matrix

        matrices = {name: score_matrix([episodes[m] for m in members]) for name, members in groups.items()}
        configurations = configuration_statistics(
            matrices, baseline=args.baseline if args.baseline in groups else None, reps=args.bootstrap_reps
        )
        print(_format_configurations(configurations, args.baseline))
    result = {
        "suite": suite["name"],
        "suite_version": suite["version"],
        "package_version": __version__,
        "commit": git_commit(),
        "command": "python evaluate.py " + shlex.join(argv_list),
        "policies": {p: {**scored[p], "episodes": [_strip(r) for r in episodes[p]]} for p in specs},
        "configurations": None
        if configurations is None
        else {name: {"members": groups[name], **stats} for name, stats in configurations.items()},
        "timing": {
            "wall_time_s": wall,
            "workers": args.workers,
            "backend": args.backend,
            "machine": platform.platform(),
            "episode_wall_time_s": {p: sum(r["wall_time_s"] for r in episodes[p]) for p in specs},
        },
    }
    safe = json_safe(result)
    if args.out is not None:  # the two files as a pair: neither replaced unless both are written
        atomic_write_files(
            {
                args.out / "results.json": json.dumps(safe, indent=2) + "\n",
                args.out / "episodes.csv": csv_text(episodes),
            }
        )
        if args.plots:
            plot_summary(args.out / "summary.png", scored)
            plot_histories(args.out, episodes, args.plot_scenarios)
            if configurations is not None:
                from .statistics import plot_performance_profiles

                plot_performance_profiles(args.out / "performance_profiles.png", matrices, reps=args.bootstrap_reps)
        print(f"wrote {args.out}/results.json, episodes.csv" + (" and plots" if args.plots else ""))
    if args.json is not None:
        atomic_write_json(args.json, safe)
        print(f"wrote {args.json}")
    if args.out is None and args.json is None:
        print("nothing was saved: pass --out DIR (or --json FILE) to keep the results")
    return 0


def results(argv: Sequence[str]) -> dict:
    """``evaluate.py ARGV --json FILE`` in this process, returning the file's document (for the
    scripts that build on evaluations: the leaderboard, the zoo's selection, seed ranking).
    Raises KeyboardInterrupt if it was interrupted (Ctrl-C: the caller exits 130 as the
    command would), SystemExit naming the command if it failed."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "results.json"
        argv = [*argv, "--json", str(out), "--no-progress"]
        code = main(argv)
        if code == 130:
            raise KeyboardInterrupt
        if code != 0:
            raise SystemExit(f"evaluate.py {' '.join(argv)} failed with exit code {code}")
        return json.loads(out.read_text(encoding="utf-8"))


def _format_configurations(stats: dict, baseline: str) -> str:
    key = f"p_improvement_over_{baseline}"
    lines = [
        f"{'configuration':30s} {'runs':>4s}  {'IQM [95 % CI]':>22s}  {'mean [95 % CI]':>22s}  "
        f"P(improve over {baseline})",
        "-" * 110,
    ]
    for name, s in stats.items():
        p = f"{s[key]:.2f} [{s[key + '_ci95'][0]:.2f}, {s[key + '_ci95'][1]:.2f}]" if key in s else "-"
        lines.append(
            f"{name[:30]:30s} {s['runs']:4d}  {s['iqm']:6.1f} [{s['iqm_ci95'][0]:5.1f}, {s['iqm_ci95'][1]:5.1f}]"
            f"  {s['mean']:6.1f} [{s['mean_ci95'][0]:5.1f}, {s['mean_ci95'][1]:5.1f}]  {p}"
        )
    lines.append("over seeds (runs) and scenarios; stratified bootstrap 95 % intervals (rliable, Agarwal et al. 2021)")
    return "\n".join(lines)


def _strip(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.startswith("_") and k != "wall_time_s"}


if __name__ == "__main__":
    raise SystemExit(main())
