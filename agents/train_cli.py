"""The ``train.py`` command: argument parsing; the logic is in ``agents.training``."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from .loading import ALGOS
from .training import TrainError, parse_overrides, train

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="train.py", description="Train an SB3 agent on FaultAircraft-v0.")
    ap.add_argument("--algo", required=True, help=f"one of {', '.join(ALGOS)}")
    ap.add_argument("--total-timesteps", type=int, default=None, help="default: n_timesteps of the YAML file")
    ap.add_argument("--seed", type=int, default=0, help="training seed, below 1e9 (evaluation seeds are above)")
    ap.add_argument("--n-envs", type=int, default=None, help="batched envs (default: the YAML file's n_envs)")
    ap.add_argument(
        "--env-kwargs", default="{}", help='JSON of FaultAircraftEnv arguments, e.g. \'{"turbulence": "light"}\''
    )
    ap.add_argument("--hyperparams", nargs="*", default=[], metavar="KEY=VALUE", help="override YAML hyperparameters")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--log-dir", default="runs")
    ap.add_argument("--resume", default=None, help="model.zip (or its folder) to continue from")
    ap.add_argument("--residual", default=None, choices=["lqr", "sdre"], help="learn a correction to this controller")
    ap.add_argument("--residual-scale", type=float, default=0.1, help="scale of the correction (action units)")
    ap.add_argument("--eval-freq", type=int, default=50_000, help="env steps between validation-suite scores")
    ap.add_argument("--eval-scenarios", type=int, default=10, help="validation scenarios per score")
    ap.add_argument("--checkpoint-freq", type=int, default=0, help="env steps between checkpoints (0: none)")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("-v", "--verbose", type=int, default=0)
    args = ap.parse_args(argv)
    if args.algo not in ALGOS:
        ap.error(f"unknown --algo {args.algo!r}; choose from {', '.join(ALGOS)}")
    try:
        env_kwargs = json.loads(args.env_kwargs)
    except json.JSONDecodeError as exc:
        print(f"train.py: error: --env-kwargs is not valid JSON: {exc}", file=sys.stderr)
        return 2
    if not isinstance(env_kwargs, dict):
        print(f"train.py: error: --env-kwargs must be a JSON object, got {args.env_kwargs!r}", file=sys.stderr)
        return 2
    try:
        run_dir = train(
            args.algo,
            args.total_timesteps,
            args.seed,
            args.n_envs,
            env_kwargs,
            parse_overrides(args.hyperparams),
            args.device,
            args.log_dir,
            args.resume,
            args.residual,
            args.residual_scale,
            args.eval_freq,
            args.eval_scenarios,
            args.checkpoint_freq,
            progress_bar=not args.no_progress and sys.stderr.isatty(),
            argv=list(sys.argv[1:] if argv is None else argv),
            verbose=args.verbose,
        )
    except (TrainError, ValueError) as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"train.py: interrupted; final checkpoint saved in {exc}", file=sys.stderr)
        return 130
    print(f"run saved in {run_dir}")
    return 0
