"""The ``sweep.py`` command: argument parsing; the logic is in ``agents.sweep``."""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence

from .algos import ALGOS
from .train_cli import HelpFormatter, _int_at_least, add_run_arguments, parse_env_kwargs

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="sweep.py",
        description="Train algorithms x seeds as Ray tasks, on this machine or a Ray cluster. Each run is "
        "the run 'python train.py' would make, in its own folder under --log-dir; runs already done there "
        "are skipped, so the same command resumes a sweep.",
        epilog="A local Ray instance is started unless --address (or RAY_ADDRESS) names a cluster: "
        "'ray start --head' on one machine, 'ray start --address HEAD:6379' on the others, then "
        "'python sweep.py --address HEAD:6379 ...' with --log-dir on storage every node can write. "
        "Ctrl-C cancels every run.",
        formatter_class=HelpFormatter,
    )
    ap.add_argument("--algo", required=True, help=f"comma-separated, from {', '.join(ALGOS)}")
    ap.add_argument("--seeds", default="0-4", help="seeds and ranges, e.g. 0-4 or 0,2,5-7")
    add_run_arguments(ap)
    ap.add_argument("--address", default=None, help="Ray cluster to join (default: RAY_ADDRESS, else local)")
    ap.add_argument("--cpus-per-run", type=float, default=1.0, help="CPUs Ray reserves for each run")
    ap.add_argument("--gpus-per-run", type=float, default=0.0, help="GPUs Ray reserves for each run (cuda if > 0)")
    ap.add_argument("--max-retries", type=_int_at_least(0), default=2, help="retries of a run whose worker dies")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    algos = [a.strip() for a in args.algo.split(",") if a.strip()]
    bad = [a for a in algos if a not in ALGOS]
    if not algos or bad:
        ap.error(f"--algo {args.algo!r}: allowed are {', '.join(ALGOS)}")
    if not (math.isfinite(args.cpus_per_run) and args.cpus_per_run > 0):
        ap.error(f"--cpus-per-run {args.cpus_per_run!r}: allowed is a finite number > 0")
    if not (math.isfinite(args.gpus_per_run) and args.gpus_per_run >= 0):
        ap.error(f"--gpus-per-run {args.gpus_per_run!r}: allowed is a finite number >= 0")
    if args.residual_scale is not None and not (0.0 < args.residual_scale <= 1.0):
        ap.error(f"--residual-scale {args.residual_scale!r}: allowed is a number in (0, 1]")
    if args.residual_scale is not None and args.residual is None:
        ap.error(
            f"--residual-scale {args.residual_scale!r} without --residual: it scales a residual agent's correction"
        )
    from fault_aircraft_env.runners import check_ray_address
    from fault_aircraft_env.suites import EVAL_SEED_MIN
    from fault_aircraft_env.task import TaskConfig

    from .algos import default_lib
    from .sweep import RunSpec, parse_seeds, run_sweep
    from .training import TrainError, check_eval_scenarios, check_lib, load_hyperparams, parse_overrides

    try:
        seeds = parse_seeds(args.seeds, limit=EVAL_SEED_MIN)
        check_ray_address(args.address or os.environ.get("RAY_ADDRESS"))  # before Ray retries it for minutes
        check_eval_scenarios(args.eval_scenarios)
        env_kwargs = parse_env_kwargs(args.env_kwargs)
        if env_kwargs is not None:
            TaskConfig.from_kwargs(env_kwargs)
        overrides = parse_overrides(args.hyperparams)
        for a in algos:  # every run's hyperparameters are checked before the first one starts
            lib = args.lib or default_lib(a)
            check_lib(lib, a, load_hyperparams(a, overrides), args.residual, defaulted=args.lib is None)
        specs = [
            RunSpec(
                a,
                s,
                args.total_timesteps,
                args.n_envs,
                env_kwargs,
                overrides or None,
                args.residual,
                args.residual_scale,
                args.eval_freq,
                args.eval_scenarios,
                args.checkpoint_freq,
                args.task,
                args.lib,
                args.select_last,
            )
            for a in algos
            for s in seeds
        ]
        runs = run_sweep(specs, args.log_dir, args.address, args.cpus_per_run, args.gpus_per_run, args.max_retries)
    except (TrainError, ValueError) as exc:
        print(f"sweep.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "sweep.py: interrupted; every run was cancelled (finished runs are kept, unfinished folders removed)",
            file=sys.stderr,
        )
        return 130
    print(f"{len(runs)} runs in {args.log_dir}")
    return 0
