"""The ``train.py`` command: argument parsing; the logic is in ``agents.training``.

Kept light: ``--help`` and bad arguments answer without importing torch or SB3.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from collections.abc import Sequence

from fault_aircraft_env.baselines import RESIDUAL_BASES
from fault_aircraft_env.suites import TRAINING_TASKS

from .algos import ALGOS, DEFAULT_LIBS, LIBS, SBX_ALGOS
from .options import DEFAULT_RESIDUAL_SCALE
from .run_config import EVAL_DEFAULTS
from .selection import SELECT_LAST

__all__ = ["add_run_arguments", "build_parser", "main", "parse_env_kwargs"]


def _int_at_least(minimum: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"{v} is below {minimum}; allowed: an integer >= {minimum}")
        return v

    return parse


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each default, unless the help already says it or there is none (None)."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default is None or action.default is False or "default" in text:
            return text
        return super()._get_help_string(action)


def add_run_arguments(ap: argparse.ArgumentParser, resumable: bool = False) -> None:
    """The arguments that define a run, shared by train.py and sweep.py; ``resumable``: the
    parser has ``--resume`` (train.py's), whose run keeps its own validation settings."""
    ap.add_argument(
        "--lib",
        choices=LIBS,
        default=None,
        help="sb3: Stable-Baselines3 (torch); sbx: SBX (JAX), faster, for "
        f"{', '.join(SBX_ALGOS)}, without critic warm-up or residual agents, with CAPS for SAC and TQC (default: "
        f"sbx for {' and '.join(a.upper() for a in DEFAULT_LIBS)}, sb3 for the others, or with --resume the run's own)",
    )
    ap.add_argument(
        "--task",
        default=None,
        choices=list(TRAINING_TASKS),
        help="the conditions episodes are drawn from: default (the env's defaults), hard (as the hard suite: "
        "turbulence light to severe, sensor noise and bias, jams of every surface, partial and combined failures, "
        "1500-8000 m, Mach 0.35-0.65, 90 s) or damage (as the damage suite: undetected damage alone or with an "
        "engine loss or jam, over the hard envelope, on an aircraft drawn with 10 %% model uncertainty) or frontier "
        "(as the frontier suite's families: severe damage with a second failure, hydraulic loss), from training "
        "seeds only; --env-kwargs go on top (default: default)",
    )
    ap.add_argument(
        "--total-timesteps", type=_int_at_least(1), default=None, help="env steps (default: the YAML n_timesteps)"
    )
    ap.add_argument("--n-envs", type=_int_at_least(1), default=None, help="batched envs (default: the YAML n_envs)")
    ap.add_argument(
        "--env-kwargs",
        default=None,
        help='JSON object of FaultAircraftEnv settings, e.g. \'{"turbulence": "light"}\' (default: the env '
        "defaults, or the resumed run's own)",
    )
    ap.add_argument(  # given twice, the lists add up (argparse's default would drop the first)
        "--hyperparams",
        nargs="*",
        action="extend",
        default=[],
        metavar="KEY=VALUE",
        help="override YAML hyperparameters",
    )
    ap.add_argument("--log-dir", default="runs", help="folder that receives the run folders")
    ap.add_argument("--residual", default=None, choices=RESIDUAL_BASES, help="learn a correction to this controller")
    ap.add_argument(
        "--residual-scale",
        type=float,
        default=None,
        help=f"scale of the correction, in (0, 1] (default {DEFAULT_RESIDUAL_SCALE})",
    )

    # train.py's None: the default, or a resumed run's own (agents/training.resolve_settings)
    def validation_default(value: int) -> tuple[int | None, str]:
        return (None, f" (default: {value}, or with --resume the run's own)") if resumable else (value, "")

    (freq, freq_end), (count, count_end), (last, last_end) = map(
        validation_default, (EVAL_DEFAULTS["eval_freq"], EVAL_DEFAULTS["eval_scenarios"], SELECT_LAST)
    )
    ap.add_argument(
        "--eval-freq",
        type=_int_at_least(1),
        default=freq,
        help="env steps between validation scores" + freq_end,
    )
    ap.add_argument(
        "--eval-scenarios",
        type=_int_at_least(1),
        default=count,
        help="validation scenarios per score (at most the smallest validation suite's count)" + count_end,
    )
    ap.add_argument(
        "--select-last",
        type=_int_at_least(0),
        default=last,
        help="at the end, the last K validated models and the best so far fly the whole validation suite, and "
        "best/ becomes the one that survives the most, then scores the most (selection.csv; 0: best/ stays the "
        "best score during training)" + last_end,
    )
    ap.add_argument(
        "--checkpoint-freq", type=_int_at_least(0), default=0, help="env steps between checkpoints (0: none)"
    )


def parse_env_kwargs(text: str | None) -> dict | None:
    """--env-kwargs: None, or a JSON object (ValueError naming the problem otherwise)."""
    if text is None:
        return None
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--env-kwargs is not valid JSON: {exc}") from None
    except RecursionError:
        raise ValueError("--env-kwargs is nested too deep to be settings") from None
    if not isinstance(value, dict):
        raise ValueError(f"--env-kwargs must be a JSON object, got {text!r}")
    return value


def _yaml_defaults() -> str:
    """Each algorithm's default step count and batched envs, read from its YAML file."""
    from pathlib import Path

    import yaml

    parts = []
    for algo in ALGOS:
        doc = yaml.safe_load((Path(__file__).parent / "hyperparams" / f"{algo}.yml").read_text())
        hp = next(iter(doc.values()))
        parts.append(f"{algo} {hp['n_timesteps']:,} steps with {hp.get('n_envs', 1)} env(s)")
    return "; ".join(parts)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="train.py",
        description="Train an SB3 or SBX agent on FaultAircraft-v0. Each run gets its own folder "
        "LOG_DIR/ALGO_DATE-TIME_sSEED with model.zip, normalization.json, config.json (command, seed, "
        "settings, versions), best/ (best on the validation suite), eval.csv and TensorBoard logs.",
        epilog=f"Step counts and batched envs default to agents/hyperparams/ALGO.yml: {_yaml_defaults()}. "
        "Ctrl-C or SIGTERM saves "
        "a final checkpoint (exit 130 or 143). A resumed model.zip is read without unpickling anything "
        "(--trust-model for a file of your own that predates that form).",
        formatter_class=HelpFormatter,
    )
    ap.add_argument(
        "--algo", required=True, choices=ALGOS, help="the algorithm (SB3's, sb3-contrib's or SBX's: see --lib)"
    )
    ap.add_argument(
        "--seed",
        type=int,
        default=None,
        help="training seed, in [0, 1e9) (evaluation seeds are above); default 0, or with --resume the run's own",
    )
    add_run_arguments(ap, resumable=True)
    ap.add_argument("--device", default="cpu", help="torch device (cpu, cuda, auto)")
    ap.add_argument(
        "--threads",
        type=_int_at_least(1),
        default=None,
        help="torch and BLAS threads (default: torch's own, one per core); set 1 when runs share the cores "
        "(benchmarks/bench_train.py measures both)",
    )
    ap.add_argument("--resume", default=None, help="model.zip (or its folder) to continue, with its run's settings")
    ap.add_argument(
        "--trust-model",
        action="store_true",
        help="with --resume: unpickle the archive's pickled entries, which runs any code they hold (only for a "
        "file of your own that the safe reader refuses)",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar (there is none off a terminal)")
    ap.add_argument("-v", "--verbose", type=int, default=0, help="SB3 verbosity (0, 1, 2), and validation lines")
    return ap


#: what training imports that the package's core install lacks (the rl extra)
_RL_MODULES = ("yaml", "torch", "stable_baselines3")


def main(argv: Sequence[str] | None = None) -> int:
    import importlib.util

    missing = [m for m in _RL_MODULES if importlib.util.find_spec(m) is None]
    if missing:  # one line, naming the command that installs them, not an import traceback
        print(
            f"train.py: error: training needs the rl extra ({', '.join(missing)} missing): "
            "pip install -c constraints.txt -e '.[rl]'",
            file=sys.stderr,
        )
        return 2
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        env_kwargs = parse_env_kwargs(args.env_kwargs)
    except ValueError as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    from .training import Interrupted, TrainError, parse_overrides, pinned_threads, train

    try:
        with pinned_threads(args.threads):
            run_dir = train(
                args.algo,
                total_timesteps=args.total_timesteps,
                seed=args.seed,
                n_envs=args.n_envs,
                env_kwargs=env_kwargs,
                hyperparams=parse_overrides(args.hyperparams),
                device=args.device,
                log_dir=args.log_dir,
                resume=args.resume,
                trust_model=args.trust_model,
                residual=args.residual,
                residual_scale=args.residual_scale,
                eval_freq=args.eval_freq,
                eval_scenarios=args.eval_scenarios,
                checkpoint_freq=args.checkpoint_freq,
                select_last=args.select_last,
                task=args.task,
                progress_bar=not args.no_progress and sys.stderr.isatty(),
                argv=list(sys.argv[1:] if argv is None else argv),
                verbose=args.verbose,
                lib=args.lib,
            )
    except (TrainError, ValueError) as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(f"train.py: interrupted; final checkpoint saved in {exc.run_dir}", file=sys.stderr)
        return 128 + exc.signum
    best = shlex.quote(str(run_dir / "best" / "model.zip"))
    print(f"run saved in {run_dir}; score it with: python evaluate.py --policy {best}")
    return 0
