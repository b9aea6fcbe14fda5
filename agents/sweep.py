"""Training sweeps (algorithms x seeds) as Ray tasks: the logic behind ``sweep.py``.

Each run is one Ray task that calls :func:`agents.training.train` exactly as ``train.py``
does, so its run folder, config and results are those of a run started by hand. Ray is the
engine: ``ray.init()`` starts a local instance on this machine unless ``address`` (or the
``RAY_ADDRESS`` environment variable) names a running cluster to join.

- **Resources**: each run asks for ``cpus`` CPUs and ``gpus`` GPUs; Ray places it where they
  are free, and torch and BLAS in the run use that many threads.
- **Faults**: a run whose worker process dies (a killed process, a lost node) is retried
  ``max_retries`` times. A run that fails for a reason of its own (a bad argument) is not:
  retrying would fail the same way.
- **Resume**: a run counts as done when a folder under ``log_dir`` holds a finished run with
  the same algorithm, seed, step count and settings (its ``config.json``, not interrupted,
  with ``model.zip``; a resumed run counts with its steps done). Running the same sweep again
  skips those and trains the rest. A run that was cut short (a retried task whose worker died,
  a cancelled sweep) continues from its furthest checkpoint (``--checkpoint-freq``, or the
  final one an interrupted run saves) instead of from step 0.
- **Ctrl-C** cancels every pending and running run (their processes are killed) and shuts
  Ray down; no worker is left running.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from fault_aircraft_env.baselines import PolicyError
from fault_aircraft_env.runners import ray_each, ray_init

from .run_config import EVAL_DEFAULTS, RunConfig
from .selection import SELECT_LAST
from .training import TrainError

__all__ = ["RunSpec", "completed_run", "parse_seeds", "resumable_checkpoint", "run_sweep"]


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One training run of a sweep: ``train()``'s arguments."""

    algo: str
    seed: int
    total_timesteps: int | None = None
    n_envs: int | None = None
    env_kwargs: dict[str, Any] | None = None
    hyperparams: dict[str, Any] | None = None
    residual: str | None = None
    residual_scale: float | None = None
    eval_freq: int = EVAL_DEFAULTS["eval_freq"]
    eval_scenarios: int = EVAL_DEFAULTS["eval_scenarios"]
    checkpoint_freq: int = 0
    task: str | None = None
    lib: str | None = None
    select_last: int = SELECT_LAST

    def settings(self) -> dict[str, Any]:
        """The run's settings as ``train()`` and :class:`agents.training.RunRequest` take them
        (the algorithm apart)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "algo"}

    def argv(self) -> list[str]:
        """The train.py arguments of this run, as recorded in its config's command."""
        out = ["--algo", self.algo, "--seed", str(self.seed)]
        if self.task is not None:
            out += ["--task", self.task]
        if self.total_timesteps is not None:
            out += ["--total-timesteps", str(self.total_timesteps)]
        if self.n_envs is not None:
            out += ["--n-envs", str(self.n_envs)]
        if self.env_kwargs:
            out += ["--env-kwargs", json.dumps(self.env_kwargs)]
        if self.hyperparams:
            out += ["--hyperparams", *(f"{k}={json.dumps(v)}" for k, v in self.hyperparams.items())]
        if self.residual:
            out += ["--residual", self.residual]
        if self.residual_scale is not None:
            out += ["--residual-scale", str(self.residual_scale)]
        out += ["--eval-freq", str(self.eval_freq), "--eval-scenarios", str(self.eval_scenarios)]
        if self.checkpoint_freq:
            out += ["--checkpoint-freq", str(self.checkpoint_freq)]
        if self.lib is not None:
            out += ["--lib", self.lib]
        if self.select_last != SELECT_LAST:
            out += ["--select-last", str(self.select_last)]
        return out


MAX_SWEEP_RUNS = 10_000  # far beyond any machine's sweep; a range past it is a typo


def parse_seeds(text: str, limit: int | None = None) -> list[int]:
    """``"0-4"``, ``"3"`` or ``"0,2,5-7"`` as a sorted list of distinct seeds, each below
    ``limit`` (if given) and at most ``MAX_SWEEP_RUNS`` of them; the bounds are checked before
    a range is expanded."""
    seeds: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part[1:]:
                a, b = part.split("-", 1) if not part.startswith("-") else (part, "")
                lo, hi = int(a), int(b)
                if hi < lo:
                    raise ValueError
                if limit is not None and hi >= limit:
                    raise OverflowError(
                        f"--seeds {text!r}: {hi} is not below {limit}, the first seed kept for evaluation"
                    )
                if hi - lo + 1 + len(seeds) > MAX_SWEEP_RUNS:
                    raise OverflowError(
                        f"--seeds {text!r}: {hi - lo + 1} seeds in {part}; allowed are at most {MAX_SWEEP_RUNS} runs"
                    )
                seeds.update(range(lo, hi + 1))
            else:
                seeds.add(int(part))
        except OverflowError as exc:
            raise ValueError(str(exc)) from None
        except ValueError:
            raise ValueError(f"--seeds {text!r}: allowed are seeds and ranges such as 0-4 or 0,2,5-7") from None
    if any(s < 0 for s in seeds):
        raise ValueError(f"--seeds {text!r}: seeds must be non-negative")
    if limit is not None and any(s >= limit for s in seeds):
        raise ValueError(f"--seeds {text!r}: training seeds must lie below {limit}")
    return sorted(seeds)


def _matches(cfg: RunConfig, spec: RunSpec) -> bool:
    """Whether the run ``cfg`` recorded is the run ``spec`` asks for: the same configuration
    (:meth:`RunConfig.identity` of what train.py resolves the spec to), seed, length and batch."""
    from .training import RunRequest, resolve

    want = resolve(RunRequest(spec.algo, **spec.settings())).config
    want_steps = _want_steps(spec)
    steps_ok = cfg.total_timesteps == want_steps or (
        bool(cfg.resumed_from) and int(cfg.timesteps_done or 0) >= want_steps
    )
    return (
        cfg.identity() == want.identity()
        and cfg.seed == want.seed
        and steps_ok
        and (spec.n_envs is None or cfg.n_envs == spec.n_envs)
    )


def _want_steps(spec: RunSpec) -> int:
    from .training import load_hyperparams

    return spec.total_timesteps or int(load_hyperparams(spec.algo)["n_timesteps"])


def resumable_checkpoint(log_dir: Path, spec: RunSpec) -> tuple[Path, int] | None:
    """The furthest checkpoint (model file, steps done) of an unfinished run of ``spec`` under
    ``log_dir``, or None."""
    best: tuple[Path, int] | None = None
    for folder, cfg in _runs(log_dir):
        if not _matches(cfg, spec) or cfg.finished:
            continue
        found = []
        if cfg.interrupted and (folder / "model.zip").is_file():
            found.append((folder / "model.zip", int(cfg.timesteps_done or 0)))
        for ckpt, ckpt_cfg in _runs(folder / "checkpoints", "step_*"):
            if ckpt_cfg.timesteps_done is not None and (ckpt / "model.zip").is_file():
                found.append((ckpt / "model.zip", ckpt_cfg.timesteps_done))
        for item in found:
            if best is None or item[1] > best[1]:
                best = item
    return best


def completed_run(log_dir: Path, spec: RunSpec) -> Path | None:
    """A finished run of ``spec`` under ``log_dir`` (see the module docstring), or None."""
    for folder, cfg in _runs(log_dir):
        if cfg.finished and (folder / "model.zip").is_file() and _matches(cfg, spec):
            return folder
    return None


def _runs(log_dir: Path, pattern: str = "*") -> list[tuple[Path, RunConfig]]:
    """The model folders under ``log_dir`` and their configs; a folder whose config.json is
    damaged or from another schema is not a run this sweep made, and is passed over."""
    out = []
    for folder in sorted(Path(log_dir).glob(pattern)):
        try:
            cfg = RunConfig.read(folder) if folder.is_dir() else None
        except (OSError, PolicyError):
            continue
        if cfg is not None:
            out.append((folder, cfg))
    return out


def _remove_unfinished(log_dir: Path, before: set[str]) -> None:
    """Remove the run folders a cancelled sweep made that hold no model: a rerun would otherwise
    find them beside its own, half-written (config, best/, eval.csv, no model.zip)."""
    for folder in log_dir.iterdir():
        if folder.name not in before and folder.is_dir() and not (folder / "model.zip").is_file():
            shutil.rmtree(folder, ignore_errors=True)


def _train_task(spec: RunSpec, log_dir: str, device: str, threads: int) -> str:
    """Body of one Ray task: pin the threads, then train as train.py would, from the furthest
    checkpoint of an earlier attempt at the same run if there is one (a retry after its worker
    died resumes, not restarts)."""
    from .training import pinned_threads, train

    ckpt = resumable_checkpoint(Path(log_dir), spec)
    with pinned_threads(threads):
        if ckpt is not None and ckpt[1] < _want_steps(spec):
            path, steps = ckpt
            run_dir = train(  # the run's own env settings, residual and task come with the resume
                spec.algo,
                total_timesteps=_want_steps(spec) - steps,
                seed=spec.seed,
                n_envs=spec.n_envs,
                hyperparams=spec.hyperparams,
                device=device,
                log_dir=log_dir,
                resume=str(path),
                eval_freq=spec.eval_freq,
                eval_scenarios=spec.eval_scenarios,
                checkpoint_freq=spec.checkpoint_freq,
                select_last=spec.select_last,
                argv=[*spec.argv(), "--resume", str(path)],
                lib=spec.lib,
            )
            return str(run_dir)
        run_dir = train(spec.algo, device=device, log_dir=log_dir, argv=spec.argv(), **spec.settings())
    return str(run_dir)


def run_sweep(
    specs: Sequence[RunSpec],
    log_dir: str | Path = "runs",
    address: str | None = None,
    cpus: float = 1.0,
    gpus: float = 0.0,
    max_retries: int = 2,
    report: Callable[[str], None] = print,
) -> list[str]:
    """Train every spec not already done under ``log_dir``; returns the run folder of each spec.

    Raises
    ------
    TrainError
        If a run fails for a reason of its own (the message names the run); the other runs
        are finished first, so one bad run does not waste the sweep.
    KeyboardInterrupt
        After cancelling every run and shutting Ray down.
    """
    import ray

    log_dir = Path(log_dir).resolve()
    if log_dir.exists() and not log_dir.is_dir():
        raise TrainError(f"--log-dir {str(log_dir)!r} is a file; allowed is a folder")
    done: list[str | None] = [None] * len(specs)
    todo: list[int] = []
    for k, spec in enumerate(specs):
        prev = completed_run(log_dir, spec)
        if prev is not None:
            done[k] = str(prev)
            report(f"skip {spec.algo} seed {spec.seed}: done in {prev}")
        else:
            todo.append(k)
    if not todo:
        return [str(d) for d in done]
    log_dir.mkdir(parents=True, exist_ok=True)
    started_here = ray_init(address)
    threads = max(1, int(cpus))
    device = "cuda" if gpus > 0 else "cpu"
    task = ray.remote(_train_task).options(
        num_cpus=cpus,
        num_gpus=gpus,
        max_retries=max_retries,
        runtime_env={"env_vars": {"OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}},
    )
    errors: list[str] = []

    def finished(j: int, fetch) -> None:
        k = todo[j]
        spec = specs[k]
        try:
            done[k] = fetch()
            report(f"done {spec.algo} seed {spec.seed}: {done[k]}")
        except ray.exceptions.RayTaskError as exc:  # the run's own error, after its retries
            errors.append(f"{spec.algo} seed {spec.seed}: {exc.cause!r}")
            report(f"failed {spec.algo} seed {spec.seed}: {exc.cause!r}")

    before = {p.name for p in log_dir.iterdir()}
    interrupted = False
    try:
        ray_each([task.remote(specs[k], str(log_dir), device, threads) for k in todo], finished)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        if started_here:
            ray.shutdown()
        if interrupted:  # the cancelled runs were killed mid-way: their folders hold no model to keep
            _remove_unfinished(log_dir, before)
    if errors:
        raise TrainError("runs failed: " + "; ".join(errors))
    return [str(d) for d in done]
