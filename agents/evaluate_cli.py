"""The ``evaluate.py`` command: argument parsing and output, all logic imported."""

from __future__ import annotations

import argparse
import datetime as dt
import os
import shlex
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from fault_aircraft_env.atomic import atomic_write_text, temp_name_ok
from fault_aircraft_env.baselines import PolicyError
from fault_aircraft_env.failures import FailureError
from fault_aircraft_env.params import ParamsError
from fault_aircraft_env.physics import PHYSICS_VERSION
from fault_aircraft_env.runners import WorkerLostError, check_ray_address
from fault_aircraft_env.suites import SEED_LIMIT, SUITE_NAMES, SuiteError

from .evaluation import AUTO_PARALLEL_S, CLASSICAL, auto_workers, evaluate, parse_policies, resolve_suite
from .policies import check_policy_spec

__all__ = ["build_parser", "main"]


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
    ap.add_argument(
        "--trust-model",
        action="store_true",
        help="unpickle the model archives' pickled entries, which runs any code they hold: only for files of your "
        "own that the safe reader refuses (an SBX model saved before it)",
    )
    ap.add_argument("--suite", default="default", help=f"{', '.join(SUITE_NAMES)}, or a suite JSON file")
    ap.add_argument(
        "--failure",
        default=None,
        help='one ad-hoc scenario instead of a suite, e.g. \'{"type": "rudder_jam", "angle_deg": -4, '
        '"onset_s": 10}\' (at 4000 m, Mach 0.5)',
    )
    ap.add_argument(
        "--without-failures",
        action="store_true",
        help="fly every scenario with its failures and damage taken out, start, turbulence, noise and seed kept: "
        "what is lost then is lost to the start or the turbulence, not to the failure",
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


# what a results file takes per episode flown, with room to spare (its per-episode rows and
# episodes.csv), and what the plots of --plots take in all
_BYTES_PER_EPISODE = 8 * 1024
_PLOT_BYTES = 32 * 2**20


def _check_outputs(out: Path | None, json_path: Path | None, need_bytes: int) -> None:
    """Refuse an unusable --out or --json before anything flies (a run that fails to save
    at the end loses all its work): the kind of path, a temporary file made and removed where
    each will be written (a read-only or virtual folder, a name too long), and the free space
    the results will need."""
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
        try:
            temp_name_ok(path / "results.json" if want_dir else path)
        except OSError as exc:
            raise ValueError(f"{flag} {str(path)!r} cannot be written: {exc.strerror or exc}") from None
        free = shutil.disk_usage(parent).free
        if free < need_bytes:
            raise ValueError(
                f"{flag} {str(path)!r}: {free / 2**20:.1f} MiB free on its disk, and the results need about "
                f"{need_bytes / 2**20:.1f} MiB"
            )


def _kernels_uncompiled() -> bool:
    """True where numba has not cached the task kernel yet (a fresh clone or install): the first
    run then spends its first half minute compiling, and says so."""
    import fault_aircraft_env

    cache = Path(fault_aircraft_env.__file__).parent / "__pycache__"
    return not any(cache.glob("task_kernels.*.nbi"))


def main(argv: Sequence[str] | None = None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:  # before anything flies: checking the inputs, loading the models
        print("evaluate.py: interrupted; nothing was written", file=sys.stderr)
        return 130


def _main(argv: Sequence[str] | None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    argv_list = list(sys.argv[1:] if argv is None else argv)
    groups = _checked_args(ap, args)
    specs = list(dict.fromkeys(m for members in groups.values() for m in members))
    try:
        # the suite first (cheap), so that the outputs are checked once, for what they will hold,
        # before the models load
        suite = resolve_suite(args.suite, args.failure, args.seed, args.without_failures)
        n_sc = len(suite["scenarios"][: args.episodes])
        need = n_sc * len(specs) * _BYTES_PER_EPISODE + (_PLOT_BYTES if args.plots else 0)
        _check_outputs(args.out, args.json, need)
        if args.backend == "ray":  # a dead address fails now, not after minutes of Ray's retries
            check_ray_address(args.address or os.environ.get("RAY_ADDRESS"))
        for s in specs:
            check_policy_spec(s, args.algo, args.trust_model)
    except (PolicyError, SuiteError, FailureError, ParamsError, ValueError) as exc:
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2
    if not args.no_progress and _kernels_uncompiled():
        print(
            f"{ap.prog}: compiling the flight model's kernels (numba, once: they are cached for later runs)...",
            file=sys.stderr,
        )
    if args.workers == "auto":
        from fault_aircraft_env.task import TaskConfig

        args.workers = auto_workers(specs, n_sc, TaskConfig.from_kwargs(suite.get("env_kwargs", {})).episode_steps)
    bar, progress = _progress(args, ap.prog, suite["name"], specs, n_sc)
    # SIGTERM as Ctrl-C: the temporary files of a write it interrupts are removed, and it says
    # in one line what was written (a default SIGTERM ends the process where it stands)
    previous = signal.signal(signal.SIGTERM, _terminate) if _main_thread() else None
    try:
        return _fly_and_write(args, ap.prog, suite, groups, argv_list, progress, bar)
    except KeyboardInterrupt as exc:
        print(f"{ap.prog}: interrupted; {exc.args[0] if exc.args else 'nothing was written'}", file=sys.stderr)
        return 143 if isinstance(exc, _Terminated) else 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _checked_args(ap: argparse.ArgumentParser, args: argparse.Namespace) -> dict[str, list[str]]:
    """The command line's numbers and combinations, each in range (``ap.error`` names the bad
    one; ``args.workers`` becomes a number, ``args.baseline`` LQR's where it flies), and the
    policy groups."""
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
    try:
        groups = parse_policies(args.policy)
    except PolicyError as exc:
        ap.error(str(exc))
    if args.baseline is None:
        args.baseline = "lqr" if "lqr" in groups else ""
    elif args.baseline and args.baseline not in groups:
        ap.error(f"--baseline {args.baseline!r} is not one of --policy ({', '.join(groups)}); name one of them, or ''")
    return groups


def _progress(args: argparse.Namespace, prog: str, suite: str, specs: list[str], n_sc: int):
    """The progress bar on a terminal (else None), and the callback run_suite reports to: it
    moves the bar, or off a terminal prints a line as each policy finishes."""
    bar = None
    if not args.no_progress and sys.stderr.isatty():
        from tqdm import tqdm

        # one bar over every episode; run_suite hands work out policy after policy within each
        # chunk of scenarios, so the rate so far is a fair sample and the estimate holds
        bar = tqdm(total=n_sc * len(specs), desc=suite, unit="ep")
    t0 = time.perf_counter()
    done = dict.fromkeys(specs, 0)

    def progress(spec: str, n: int) -> None:
        done[spec] += n
        if bar is not None:
            bar.update(n)
        elif not args.no_progress and done[spec] == n_sc:  # off a terminal: a line per policy
            # policies fly interleaved, chunk by chunk: the clock says when this one finished, not its own time
            done_at = time.perf_counter() - t0
            print(f"{prog}: {spec}: {n_sc} episodes flown, done {done_at:.1f} s into the run", file=sys.stderr)

    return bar, progress


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the process stands so that clean-up runs."""


def _terminate(signum, frame) -> None:
    raise _Terminated()


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _fly_and_write(args, prog: str, suite, groups, argv_list, progress, bar) -> int:
    try:
        result = evaluate(
            suite,
            groups,
            episodes=args.episodes,
            workers=args.workers,
            backend=args.backend,
            address=args.address,
            baseline=args.baseline,
            bootstrap_reps=args.bootstrap_reps,
            algo=args.algo,
            trust_model=args.trust_model,
            history_for=args.plot_scenarios if args.plots else 0,
            progress=progress,
            command="python evaluate.py " + shlex.join(argv_list),
        )
    except (PolicyError, ValueError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except WorkerLostError as exc:
        print(f"{prog}: error: {exc}; nothing was written", file=sys.stderr)
        return 1
    finally:
        if bar:
            bar.close()
    print(result.table())
    for spec, rows in result.episodes.items():
        trained = next(
            (
                r["policy_notes"]["trained_on_physics"]
                for r in rows
                if "trained_on_physics" in (r.get("policy_notes") or {})
            ),
            None,
        )
        if trained is not None:
            print(
                f"{prog}: warning: {spec} was trained on physics {trained}, and flown on {PHYSICS_VERSION}: its scores "
                "compare with others of its own physics only",
                file=sys.stderr,
            )
    if args.out is None and args.json is None:
        print("nothing was saved: pass --out DIR (or --json FILE) to keep the results")
        return 0
    written = [str(p) for p in ((args.out / "results.json", args.out / "episodes.csv") if args.out else ())]
    written += [str(args.json)] if args.json is not None else []
    try:
        result.write_results(args.out, args.json)
    except OSError as exc:  # checked before flying, yet the disk filled or the folder went away since
        fallback = _fallback(result)
        where = f"the results are in {fallback}" if fallback else "and no fallback file could be written either"
        print(f"{prog}: error: could not write {', '.join(written)}: {exc}; {where}", file=sys.stderr)
        return 1
    print(f"wrote {', '.join(written)}")
    if args.plots:
        try:
            result.write_plots(args.out, args.plot_scenarios)
        except KeyboardInterrupt as exc:
            raise type(exc)(f"{', '.join(written)} were written, the plots were not") from None
        except OSError as exc:
            print(f"{prog}: error: the results were written, the plots could not be: {exc}", file=sys.stderr)
            return 1
        print(f"wrote the plots in {args.out}")
    return 0


def _fallback(result) -> Path | None:
    """The results document in a file of its own, in the working folder or else the system's
    temporary one: what a run keeps when its outputs fail after flying."""
    name = f"evaluate-results-{dt.datetime.now().strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.json"
    for folder in (Path.cwd(), Path(tempfile.gettempdir())):
        try:
            atomic_write_text(folder / name, result.to_json_text())
            return folder / name
        except OSError:
            continue
    return None


if __name__ == "__main__":
    raise SystemExit(main())
