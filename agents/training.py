"""Train SB3 agents on FaultAircraft-v0 (the logic behind ``train.py``).

Every run writes to its own folder ``LOG_DIR/ALGO_YYYYmmdd-HHMMSS_sSEED``:

- ``model.zip``, ``normalization.json`` (if observations are normalised; JSON, so loading it
  runs no code) and ``config.json``
  (algorithm, resolved hyperparameters, env settings, residual set-up, seed, command
  line, package versions): a model folder that ``evaluate.py --policy .../model.zip`` loads;
- ``best/`` (the best model on the validation suite: at the end, with ``select_last``, the
  one of the last validated models that survives the most of the whole suite, then scores
  the most, as ``selection.csv`` records; :mod:`agents.selection`) and
  ``checkpoints/step_N/``, each a model folder of the same form, and ``eval.csv`` (the
  learning curve);
- ``tb/`` TensorBoard logs.

Training seeds must lie below ``EVAL_SEED_MIN`` (1e9): the evaluation suites' seeds are
never seen in training.
"""

from __future__ import annotations

import ast
import contextlib
import copy
import dataclasses
import datetime as dt
import importlib.util
import inspect
import math
import platform
import shlex
import shutil
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from fault_aircraft_env import ENV_ID, __version__
from fault_aircraft_env.atomic import atomic_open, temp_name_ok
from fault_aircraft_env.baselines import RESIDUAL_BASES, PolicyError
from fault_aircraft_env.checks import is_finite, short_repr
from fault_aircraft_env.physics import PHYSICS_VERSION
from fault_aircraft_env.provenance import git_commit
from fault_aircraft_env.report import survival_text
from fault_aircraft_env.suites import EVAL_SEED_MIN, TRAINING_TASKS, VALIDATION_SUITES, load_suite
from fault_aircraft_env.task import TaskConfig

from .actor import CAPS_KEYS
from .algos import ALGOS, LIBS, SBX_ALGOS, SBX_CAPS_ALGOS, SBX_ONLY, algo_class, default_lib
from .archive import load_model, save_model, schedule
from .loading import AgentPolicy
from .normalization import FILE_NAME as NORM_FILE
from .normalization import NormStats, load_stats, save_stats, to_vecnormalize
from .options import (
    _ACTOR_OPTIONS,
    _KEPT_ON_RESUME,
    _REWARD_TERMS,
    REMOVED_OPTIONS,
    ResidualSpec,
)
from .run_config import EVAL_DEFAULTS, MAX_N_ENVS, RunConfig
from .selection import CANDIDATES, SELECT_LAST, replace_best, select_best, select_pool
from .tasks import task_settings, validation_setup

__all__ = [
    "Interrupted",
    "RunRequest",
    "RunSetup",
    "TrainError",
    "build_env",
    "build_model",
    "check_hyperparams",
    "load_hyperparams",
    "make_callbacks",
    "parse_overrides",
    "resolve",
    "resolve_settings",
    "run",
    "task_settings",
    "train",
    "validation_setup",
]

HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"
# this project's own options (no SB3 algorithm takes them): in a YAML they live under
# PROJECT_SECTION, apart from the env id's section, which rl-zoo3 passes to the algorithm whole
_PROJECT_KEYS = {"residual_log_std", *_KEPT_ON_RESUME}
PROJECT_SECTION = "train_py_only"
# keys the YAML files may hold that are not the algorithm's (rl-zoo3's own, and the project's)
_OWN_KEYS = {"n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "noise_type", "noise_std", *_PROJECT_KEYS}
_OFF_POLICY = {"sac", "td3", "tqc", "ddpg", "crossq"}


class TrainError(ValueError):
    """A bad training request: unknown algorithm or hyperparameter, bad resume path, ..."""


class Interrupted(KeyboardInterrupt):
    """Training stopped by Ctrl-C (SIGINT) or SIGTERM after saving the run: ``run_dir``
    holds the final checkpoint, ``signum`` says which signal."""

    def __init__(self, run_dir: Path, signum: int):
        super().__init__(str(run_dir))
        self.run_dir, self.signum = run_dir, signum


def parse_overrides(items: list[str] | None) -> dict[str, Any]:
    """``key=value`` strings, values parsed as YAML (numbers, lists, dicts, strings)."""
    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise TrainError(f"--hyperparams {item!r}: expected key=value")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = yaml.safe_load(v)
        except yaml.YAMLError as exc:
            raise TrainError(f"--hyperparams {item!r}: value is not valid YAML: {exc}") from exc
    return out


def load_hyperparams(algo: str, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The algorithm's YAML entry for FaultAircraft-v0 and this project's own options beside it
    (``PROJECT_SECTION``), with overrides; unknown keys are errors, and so is one of the
    project's options in the env id's section (rl-zoo3 would hand it to the algorithm)."""
    if algo not in ALGOS:
        raise TrainError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    doc = yaml.safe_load(path.read_text())
    zoo_section, own = dict(doc[ENV_ID]), dict(doc.get(PROJECT_SECTION) or {})
    misplaced = sorted(set(zoo_section) & _PROJECT_KEYS) + sorted(set(own) - _PROJECT_KEYS)
    if misplaced:
        raise TrainError(
            f"{path}: {misplaced} in the wrong section: {', '.join(sorted(_PROJECT_KEYS))} belong under "
            f"{PROJECT_SECTION}, everything else under {ENV_ID}"
        )
    hp = zoo_section | own | dict(overrides or {})
    # the keywords of the algorithm's class (SBX's for an SBX-only one; SB3's otherwise, which
    # SBX's share)
    cls = algo_class(algo, "sbx" if algo in SBX_ONLY else "sb3")
    allowed = set(inspect.signature(cls.__init__).parameters) - {"self", "env", "policy"}
    bad = sorted(k for k in hp if k not in allowed | _OWN_KEYS)
    if bad:
        raise TrainError(
            f"hyperparameter(s) {bad} are not taken by {algo.upper()}; it takes: "
            f"{', '.join(sorted(allowed | _OWN_KEYS))}"
        )
    check_hyperparams(algo, hp)
    return hp


def _num(v: Any) -> bool:
    """A finite real number, not a bool (``checks.is_real``, the project's one test of it)."""
    return is_finite(v)


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _rate(v: Any) -> bool:  # a positive number or rl-zoo's lin_X schedule
    if isinstance(v, str) and v.startswith("lin_"):
        try:
            return math.isfinite(float(v[4:])) and float(v[4:]) > 0
        except ValueError:
            return False
    return _num(v) and v > 0


# what each common hyperparameter must be: (check, what is allowed)
def _net_arch_ok(v: Any) -> bool:
    """SB3's net_arch: a list of positive layer sizes, or a mapping of such lists (pi, vf, qf)."""
    if isinstance(v, dict):
        return bool(v) and all(_net_arch_ok(x) for x in v.values()) and not any(isinstance(x, dict) for x in v.values())
    return isinstance(v, list) and all(_int(x) and 1 <= x <= 65536 for x in v)


_HP_CHECKS: dict[str, tuple[Any, str]] = {
    "learning_rate": (_rate, "a positive number or lin_X"),
    "clip_range": (_rate, "a positive number or lin_X"),
    "batch_size": (lambda v: _int(v) and v >= 2, "an integer >= 2"),
    "buffer_size": (lambda v: _int(v) and v >= 1, "an integer >= 1"),
    "learning_starts": (lambda v: _int(v) and v >= 0, "an integer >= 0"),
    "n_steps": (lambda v: _int(v) and v >= 1, "an integer >= 1"),
    "n_epochs": (lambda v: _int(v) and v >= 1, "an integer >= 1"),
    "gradient_steps": (lambda v: _int(v) and (v >= 1 or v == -1), "an integer >= 1, or -1 (as many as env steps)"),
    "train_freq": (
        lambda v: (
            (_int(v) and v >= 1)
            or (isinstance(v, list) and len(v) == 2 and _int(v[0]) and v[0] >= 1 and v[1] in ("step", "episode"))
        ),
        "an integer >= 1 or [N, 'step' | 'episode']",
    ),
    "gamma": (lambda v: _num(v) and 0 < v <= 1, "a number in (0, 1]"),
    "gae_lambda": (lambda v: _num(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "tau": (lambda v: _num(v) and 0 < v <= 1, "a number in (0, 1]"),
    "max_grad_norm": (lambda v: _num(v) and v > 0, "a positive number"),
    "vf_coef": (lambda v: _num(v) and v >= 0, "a number >= 0"),
    "ent_coef": (
        lambda v: (_num(v) and v >= 0) or (isinstance(v, str) and (v == "auto" or v.startswith("auto_"))),
        "a number >= 0, 'auto' or 'auto_X'",
    ),
    "target_update_interval": (lambda v: _int(v) and v >= 1, "an integer >= 1"),
    "policy_delay": (lambda v: _int(v) and v >= 1, "an integer >= 1"),
    "top_quantiles_to_drop_per_net": (lambda v: _int(v) and v >= 0, "an integer >= 0"),
    "use_sde": (lambda v: isinstance(v, bool), "true or false"),
    "sde_sample_freq": (lambda v: _int(v) and v >= -1, "an integer >= -1"),
    "policy_kwargs": (
        lambda v: isinstance(v, dict) and _net_arch_ok(v.get("net_arch", [64])),
        "a mapping, e.g. {net_arch: [64, 64]}, whose net_arch is a list of layer sizes >= 1 "
        "(or a mapping of such lists, e.g. {pi: [64, 64], qf: [256, 256]})",
    ),
    "n_envs": (lambda v: _int(v) and v >= 1, "an integer >= 1"),
    "n_timesteps": (
        lambda v: (_int(v) and v >= 1) or (_num(v) and v >= 1 and float(v).is_integer()),
        "an integer >= 1",
    ),
    "normalize": (
        lambda v: isinstance(v, bool) or _normalize_kwargs(v) is not None,
        "true, false, or VecNormalize arguments as a mapping or its string form (rl-zoo's)",
    ),
    "noise_type": (lambda v: v in (None, "normal"), "null or 'normal'"),
    "noise_std": (lambda v: _num(v) and v >= 0, "a number >= 0"),
    "residual_log_std": (_num, "a number"),
    **dict.fromkeys(_REWARD_TERMS, (lambda v: _num(v) and v >= 0, "a number >= 0 (0: off)")),
    "critic_warmup": (lambda v: _int(v) and v >= 0, "an integer >= 0 (gradient steps; 0: off)"),
    # left the product (measured no gain): a run's config may record them off, nothing more
    **{
        key: (
            lambda v, off=off: _same(v, off),
            f"{'null' if off is None else off} only: the option left the product "
            "(docs/experiments.md names the commit that has it)",
        )
        for key, off in REMOVED_OPTIONS.items()
    },
    "caps": (
        lambda v: (
            v is None
            or (isinstance(v, dict) and set(v) <= set(CAPS_KEYS) and all(_num(x) and x >= 0 for x in v.values()))
        ),
        "null or a mapping of temporal, spatial, sigma to numbers >= 0, e.g. {temporal: 1, spatial: 0.5, sigma: 0.05}",
    ),
    "env_kwargs": (lambda v: isinstance(v, dict), "a mapping of FaultAircraftEnv settings"),
}
_NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")
_NORMALIZE_CHECKS: dict[str, tuple[Any, str]] = {
    "norm_obs": (lambda v: isinstance(v, bool), "true or false"),
    "norm_reward": (lambda v: isinstance(v, bool), "true or false"),
    "clip_obs": (lambda v: _num(v) and 0 < v < math.inf, "a positive number (every observation is clipped to it)"),
    "clip_reward": (lambda v: _num(v) and 0 < v < math.inf, "a positive number"),
    "gamma": (lambda v: _num(v) and 0 < v <= 1, "a number in (0, 1]"),
    "epsilon": (lambda v: _num(v) and 0 < v < 1, "a small positive number"),
}


def _normalize_kwargs(v: Any) -> dict[str, Any] | None:
    """VecNormalize arguments from rl-zoo's ``normalize`` entry: a mapping, or its string form
    ("{'norm_obs': True, ...}", read as a literal, never evaluated); None if it is neither."""
    if isinstance(v, str):
        try:
            v = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            return None
    return dict(v) if isinstance(v, dict) else None


def check_hyperparams(algo: str, hp: dict[str, Any]) -> None:
    """Refuse wrongly typed or out-of-range hyperparameters, naming the value and what is allowed."""
    for key, value in hp.items():
        check = _HP_CHECKS.get(key)
        if check is not None and not check[0](value):
            raise TrainError(f"hyperparameter {key} = {short_repr(value)} for {algo.upper()}: allowed is {check[1]}")
    norm = hp.get("normalize")
    if isinstance(norm, bool | None):
        return
    kwargs = _normalize_kwargs(norm)
    if kwargs is None:
        raise TrainError(f"normalize = {norm!r}: allowed is true, false or a mapping of VecNormalize arguments")
    bad = sorted(set(kwargs) - set(_NORMALIZE_KEYS), key=str)
    if bad:
        raise TrainError(f"normalize keys {bad} are unknown; allowed: {', '.join(_NORMALIZE_KEYS)}")
    for key, value in kwargs.items():
        ok, allowed = _NORMALIZE_CHECKS[key]
        if not ok(value):
            raise TrainError(f"normalize {key} = {value!r}: allowed is {allowed}")


def _same(a: Any, b: Any) -> bool:
    """Equal settings, numbers compared as numbers (0 and 0.0 are the same)."""
    if _num(a) and _num(b):
        return float(a) == float(b)
    return a == b


def _make_env(n_envs: int, env_kwargs: dict[str, Any], seed: int, residual: ResidualSpec | None):
    """The training env: the batched env through SB3's adapter, seeded, under the residual
    wrapper (whose base reads the env's settings, such as the sensor noise its jam
    re-identification allows for) and a VecMonitor."""
    from stable_baselines3.common.vec_env import VecMonitor

    from .residual import ResidualVecEnv
    from .vec_env import make_sb3_vec_env

    venv = make_sb3_vec_env(n_envs, env_kwargs)
    venv.seed(seed)
    return VecMonitor(ResidualVecEnv(venv, residual.base, residual.scale) if residual else venv)


def _save_folder(folder: Path, model, vecnorm, config: RunConfig) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with atomic_open(folder / "model.zip", "wb") as fh:
        save_model(model, fh)
    if vecnorm is not None:  # JSON, not VecNormalize's pickle: loading it cannot run code
        save_stats(folder, vecnorm)
    config.replace(timesteps_done=int(model.num_timesteps)).write(folder)


class _LiveAgent:
    """The model being trained, as a ``predict`` policy for the validation callback."""

    def __init__(self, model, vecnorm, residual: ResidualSpec | None):
        self.model, self.vecnorm, self.residual = model, vecnorm, residual

    def for_env(self, env) -> AgentPolicy:
        from fault_aircraft_env.baselines import make_policy

        stats = None if self.vecnorm is None else NormStats.from_vecnormalize(self.vecnorm)
        if self.residual is None:
            return AgentPolicy(self.model, stats)
        return AgentPolicy(self.model, stats, make_policy(self.residual.base, env), self.residual.scale)


def _check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < EVAL_SEED_MIN:
        raise TrainError(
            f"--seed {seed!r}: training seeds must be integers in [0, {EVAL_SEED_MIN}); "
            "higher seeds belong to the evaluation suites"
        )
    return seed


# run settings that --resume restores from the run's config.json; a contradicting value is refused
_RESUMED = ("env_kwargs", "residual", "residual_scale", "normalize", "task")


def check_lib(lib: str, algo: str, hp: dict[str, Any], residual: str | None, defaulted: bool = False) -> None:
    """``lib`` can train ``algo`` with hyperparameters ``hp`` (the YAML and overrides) and
    ``residual``, or a TrainError: what lives in this project's torch code and has no SBX twin
    (critic warm-up, residual agents, CAPS for other than SAC and TQC: agents/actor_sbx.py) is refused,
    never dropped. ``defaulted``: no --lib was given, and ``lib`` is the algorithm's default."""
    if lib not in LIBS:
        raise TrainError(f"--lib {lib!r}: allowed {', '.join(LIBS)}")
    if lib != "sbx":
        return
    if algo not in SBX_ALGOS:
        raise TrainError(f"--lib sbx --algo {algo}: SBX has no {algo.upper()}; choose from {', '.join(SBX_ALGOS)}")
    prefix = f"{algo.upper()} trains with SBX unless --lib sb3 is given; " if defaulted else "--lib sbx: "
    if importlib.util.find_spec("sbx") is None:
        raise TrainError(
            f"{prefix}SBX is not installed: pip install -c constraints.txt -e '.[rl]'"
            + (", or pass --lib sb3" if defaulted else "")
        )
    sbx_has = {"caps"} if algo in SBX_CAPS_ALGOS else set()
    listed = [k for k in _ACTOR_OPTIONS if hp.get(k) and k not in sbx_has]
    sb3_only = [f"{k} = {hp[k]!r}" for k in listed]
    if residual:
        sb3_only.append(f"--residual {residual}")
    if sb3_only:
        # the way out names exactly what was refused: the off value of each option, and the flag to drop
        ways_off = []
        if listed:
            ways_off.append(
                "--hyperparams "
                + " ".join(f"{k}={'null' if _ACTOR_OPTIONS[k] is None else _ACTOR_OPTIONS[k]}" for k in listed)
            )
        if residual:
            ways_off.append("no --residual")
        raise TrainError(
            f"{prefix}{', '.join(sb3_only)} {'exists' if len(sb3_only) == 1 else 'exist'} for SB3 models only "
            f"(agents/actor.py, agents/residual.py{'; caps also for SBX SAC and TQC' if 'caps' in listed else ''}); "
            f"use --lib sb3, or {' and '.join(ways_off)}"
        )


def _sbx_versions(lib: str) -> dict[str, str]:
    if lib != "sbx":
        return {}
    import jax
    import sbx

    return {"sbx_version": sbx.__version__, "jax_version": jax.__version__}


def _check_resume(path: str | None, algo: str, trust_model: bool = False) -> tuple[Path | None, RunConfig | None]:
    """The model file to resume and its run's config (the model read as it will be, so that an
    archive the safe loader refuses is refused before anything is made)."""
    if path is None:
        return None, None
    p = Path(path)
    if p.is_dir():
        p = p / "model.zip"
    if not p.is_file():
        raise TrainError(f"--resume {path!r}: no such model file")
    from .loading import load_agent

    try:
        cfg = RunConfig.read(p)
    except PolicyError as exc:
        raise TrainError(f"--resume {path!r}: {exc}") from exc
    if cfg is None:  # without it the run's task, env settings and seed are unknown: never guess them
        raise TrainError(
            f"--resume {path!r}: no config.json beside {p.name}; a resume continues a run made by train.py "
            "with the settings it recorded there"
        )
    if cfg.algo != algo:
        raise TrainError(f"--resume {path!r} is a {cfg.algo!r} run, not {algo!r}")
    try:
        load_agent(p, algo=algo, check_only=True, trust_model=trust_model)
    except PolicyError as exc:
        raise TrainError(f"--resume {path!r}: {exc}") from exc
    return p, cfg


def _resumed_settings(cfg: RunConfig, given: dict[str, Any], path: Path) -> dict[str, Any]:
    """The run's own settings for a resume: what the user gave must agree with them."""
    out = dict(given)
    for key in _RESUMED:
        have = getattr(cfg, key)
        if given.get(key) is not None and given[key] != have:
            flag = "--" + key.replace("_", "-")
            raise TrainError(
                f"--resume {str(path)!r}: the run was trained with {key} = {have!r}; {flag} {given[key]!r} "
                f"contradicts it (leave {flag} out to continue with the run's own setting)"
            )
        out[key] = have
    return out


@contextlib.contextmanager
def pinned_threads(threads: int | None):
    """torch's intra-op threads, the BLAS/OpenMP pools and the env kernel's numba threads at
    ``threads`` while training (None: leave them as they are); ``python
    benchmarks/bench_train.py --threads 1,2`` measures what threads buy. Runs side by side (a
    sweep) should take one thread each, or they contend. numba must be pinned too: its OpenMP
    kernel shares libgomp with torch, and each threaded launch sets the OpenMP thread count to
    numba's, so torch pinned alone ran on two threads again. SBX's XLA pool is sized from
    ``XLA_FLAGS`` when JAX starts, so it is set here if JAX has not started yet."""
    if threads is None:
        yield
        return
    if "jax" not in sys.modules:  # SBX's XLA reads its thread pool's size once, from the environment
        import os

        flags = os.environ.get("XLA_FLAGS", "")
        if "intra_op_parallelism_threads" not in flags:
            os.environ["XLA_FLAGS"] = (
                f"{flags} --xla_cpu_multi_thread_eigen={'true' if threads > 1 else 'false'} "
                f"intra_op_parallelism_threads={threads}"
            ).strip()
    import numba
    import torch
    from threadpoolctl import threadpool_limits

    _positive("--threads", threads)
    before = torch.get_num_threads()
    kernel_before = numba.get_num_threads()
    torch.set_num_threads(threads)
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        with threadpool_limits(threads):
            yield
    finally:
        torch.set_num_threads(before)
        numba.set_num_threads(kernel_before)


def _positive(name: str, v: Any, minimum: int = 1, maximum: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum or (maximum is not None and v > maximum):
        allowed = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise TrainError(f"{name} {short_repr(v)}: allowed is an integer {allowed}")
    return v


def _numba_threads() -> int:
    import numba

    return int(numba.get_num_threads())


def _check_device(device: str) -> None:
    """``--device``: a torch device this machine has, or a TrainError naming it."""
    import torch

    try:
        dev = torch.device(device) if device != "auto" else None
    except (RuntimeError, TypeError) as exc:
        raise TrainError(f"--device {device!r}: allowed are cpu, cuda, cuda:N, mps or auto ({exc})") from None
    if dev is not None and dev.type == "cuda" and not torch.cuda.is_available():
        raise TrainError(f"--device {device!r}: this machine has no CUDA device; use cpu or auto")
    if dev is not None and dev.type not in ("cpu", "cuda", "mps"):
        raise TrainError(f"--device {device!r}: allowed are cpu, cuda, cuda:N, mps or auto")


def check_eval_scenarios(n: int) -> None:
    """``--eval-scenarios n``, or a TrainError: every task's validation suite must hold n scenarios."""
    n_validation = min(len(load_suite(name)["scenarios"]) for name in VALIDATION_SUITES.values())
    if n > n_validation:
        raise TrainError(
            f"--eval-scenarios {n}: the validation suites have {n_validation} scenarios; allowed 1-{n_validation}"
        )


@dataclasses.dataclass(frozen=True)
class RunRequest:
    """What ``train.py`` is asked for, as given: None where the command line left a setting to
    the YAML, the defaults or a resumed run (:func:`resolve_settings`' keyword arguments)."""

    algo: str
    total_timesteps: int | None = None
    seed: int | None = None
    n_envs: int | None = None
    env_kwargs: dict[str, Any] | None = None
    hyperparams: dict[str, Any] | None = None
    device: str = "cpu"
    log_dir: str | Path = "runs"
    resume: str | None = None
    residual: str | None = None
    residual_scale: float | None = None
    eval_freq: int | None = None
    eval_scenarios: int | None = None
    checkpoint_freq: int = 0
    task: str | None = None
    progress_bar: bool = False
    argv: list[str] | None = None
    verbose: int = 0
    lib: str | None = None
    select_last: int | None = None
    trust_model: bool = False


@dataclasses.dataclass
class RunSetup:
    """A run resolved from the command line, the YAML and a resume, every input checked
    (:func:`resolve`): what the env, the model, the callbacks and the run are built from.
    ``config`` is what the run's config.json will say before its outcome is known; ``run_dir``
    and the config's provenance (commit, library versions, threads) are set by
    :func:`resolve_settings`, not by :func:`resolve`."""

    config: RunConfig
    run_dir: Path | None
    model_kwargs: dict[str, Any]  # the algorithm's own hyperparameters, rl-zoo schedules resolved
    given_hyperparams: dict[str, Any] | None  # the overrides as given, for error messages
    task_config: TaskConfig
    validation_env_kwargs: dict[str, Any]
    norm_kwargs: dict[str, Any]
    noise_type: str | None
    noise_std: float
    residual_log_std: float
    reward_terms: dict[str, float]  # the training-only reward terms by their hyperparameter names
    actor_options: dict[str, Any]
    resume_path: Path | None
    resume_cfg: RunConfig | None
    trust_model: bool  # --resume: unpickle the archive (agents/archive.py)
    device: str
    verbose: int
    progress_bar: bool
    checkpoint_freq: int


def resolve_settings(algo: str, **given: Any) -> RunSetup:
    """The run :func:`train` is asked for (``given``: :class:`RunRequest`'s fields): the flags
    and the log folder checked, the run resolved (:func:`resolve`), then named by the clock and
    stamped with its provenance (the commit, the library versions, the threads). Makes nothing.
    ``eval_freq``, ``eval_scenarios`` and ``select_last`` left as None are ``EVAL_DEFAULTS`` and
    ``SELECT_LAST``, or a resumed run's own: its validation goes on as it was, and its
    ``eval.csv`` keeps scores of one suite size."""
    request = RunRequest(algo, **given)
    _check_flags(request)
    log_dir = Path(request.log_dir)
    _check_log_dir(log_dir)
    _check_device(request.device)
    setup = resolve(request)
    cfg = setup.config
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = log_dir / f"{cfg.algo}{'_res-' + cfg.residual if cfg.residual else ''}_{stamp}_s{cfg.seed}"
    k = 1
    while run_dir.exists():
        run_dir = run_dir.with_name(f"{run_dir.name}-{k}")
        k += 1
    import stable_baselines3
    import torch

    setup.run_dir = run_dir
    setup.config = cfg.replace(
        commit=git_commit(),
        sb3_version=stable_baselines3.__version__,
        **_sbx_versions(cfg.lib),
        torch_version=torch.__version__,
        python=platform.python_version(),
        threads={"torch": torch.get_num_threads(), "numba": _numba_threads()},
    )
    return setup


def _check_flags(r: RunRequest) -> None:
    """The command line's numbers, each in its range (a TrainError names the flag)."""
    if r.seed is not None:
        _check_seed(r.seed)
    if r.total_timesteps is not None:
        _positive("--total-timesteps", r.total_timesteps)
    if r.n_envs is not None:
        _positive("--n-envs", r.n_envs, maximum=MAX_N_ENVS)
    if r.eval_freq is not None:
        _positive("--eval-freq", r.eval_freq)
    if r.eval_scenarios is not None:
        _positive("--eval-scenarios", r.eval_scenarios)
    _positive("--checkpoint-freq", r.checkpoint_freq, minimum=0)
    if r.select_last is not None:
        _positive("--select-last", r.select_last, minimum=0)
    if r.task is not None and r.task not in TRAINING_TASKS:
        raise TrainError(f"--task {r.task!r}: allowed {', '.join(TRAINING_TASKS)}")


def _check_log_dir(log_dir: Path) -> None:
    """A folder the run can be written in: checked before the model is built, not at the first save."""
    for folder in (log_dir, *log_dir.parents):
        if folder.exists():
            if not folder.is_dir():
                raise TrainError(
                    f"--log-dir {str(log_dir)!r}: {str(folder)!r} is a file; allowed is a folder (created if missing)"
                )
            break
    try:  # a read-only or virtual folder fails here, not at the first save
        temp_name_ok(log_dir / "config.json")
    except OSError as exc:
        raise TrainError(f"--log-dir {str(log_dir)!r} cannot be written: {exc.strerror or exc}") from None


def resolve(request: RunRequest) -> RunSetup:
    """The run ``request`` asks for, every input checked (a TrainError names the bad one): the
    command line's settings over the YAML's, or a resumed run's own. Pure but for reading the
    YAML and a resumed run's files: no clock, no git, no library versions or thread counts (the
    config's provenance is None, and ``run_dir`` too; :func:`resolve_settings` adds them)."""
    r = request
    given = copy.deepcopy(r.hyperparams)
    hp = copy.deepcopy(load_hyperparams(r.algo, given))  # SB3 mutates policy_kwargs in place
    resume_path, resume_cfg = _check_resume(r.resume, r.algo, r.trust_model)
    lib, lib_note = _resolve_lib(r, hp, resume_path, resume_cfg)
    seed, eval_freq, eval_scenarios, select_last = _resolve_validation(r, resume_cfg)
    settings = {"env_kwargs": r.env_kwargs, "residual": r.residual, "residual_scale": r.residual_scale, "task": r.task}
    resumed_terms: dict[str, Any] = {}
    if resume_cfg is not None:
        assert resume_path is not None
        settings = _resumed_settings(resume_cfg, settings | {"normalize": None}, resume_path)
        hp["normalize"] = resume_cfg.normalize
        resumed_terms = _resumed_terms(resume_cfg, resume_path, given)
        hp.update(resumed_terms)
    task, env_kwargs, env_overrides, spec = _resolve_env(settings, hp, resume_cfg)
    residual = spec.base if spec else None
    task_config = TaskConfig.from_kwargs(env_kwargs)  # fail now, naming the setting, not inside the first reset
    validation_suite, validation_env_kwargs = validation_setup(task, env_kwargs, env_overrides)
    n_envs = r.n_envs if r.n_envs is not None or resume_cfg is None else resume_cfg.n_envs
    n_envs = int(n_envs if n_envs is not None else hp.pop("n_envs", 1))
    hp.pop("n_envs", None)
    steps = int(r.total_timesteps if r.total_timesteps is not None else hp.pop("n_timesteps"))
    hp.pop("n_timesteps", None)
    terms = _training_terms(hp)
    left_out = _check_training_terms(r.algo, terms, residual, task_config, given, resume_cfg)
    policy = hp.pop("policy", "MlpPolicy")
    warnings = [w for w in (lib_note, left_out) if w] + _step_warnings(r.algo, lib, hp, steps, n_envs, eval_freq)
    recorded_off = {"trim_offset_penalty": 0.0} if left_out else {}  # config.json says what the run trained with
    config = RunConfig(
        algo=r.algo,
        env_id=ENV_ID,
        env_kwargs=env_kwargs,
        env_overrides=env_overrides,
        n_envs=n_envs,
        seed=seed,
        total_timesteps=steps,
        policy=policy,
        hyperparams=load_hyperparams(r.algo, copy.deepcopy(given)) | resumed_terms | recorded_off,
        normalize=terms.pop("normalize"),
        residual=residual,
        residual_scale=spec.scale if spec else None,
        task=task,
        validation_suite=validation_suite,
        eval_freq=eval_freq,
        eval_scenarios=eval_scenarios,
        select_last=select_last,
        command="python train.py " + shlex.join(r.argv if r.argv is not None else sys.argv[1:]),
        package_version=__version__,
        physics_version=PHYSICS_VERSION,
        lib=lib,
        resumed_from=None if resume_path is None else str(resume_path),
        warnings=warnings,
    )
    return RunSetup(
        config=config,
        run_dir=None,
        model_kwargs={k: schedule(v) for k, v in hp.items()},
        given_hyperparams=given,
        task_config=task_config,
        validation_env_kwargs=validation_env_kwargs,
        resume_path=resume_path,
        resume_cfg=resume_cfg,
        trust_model=r.trust_model,
        device=r.device,
        verbose=r.verbose,
        progress_bar=r.progress_bar,
        checkpoint_freq=r.checkpoint_freq,
        **terms,
    )


def _resolve_lib(r: RunRequest, hp: dict[str, Any], resume_path: Path | None, resume_cfg: RunConfig | None):
    """The library the run trains with, and why where it is not the algorithm's default."""
    run_lib = resume_cfg.lib if resume_cfg is not None else None
    if r.lib is not None and run_lib is not None and r.lib != run_lib:
        raise TrainError(f"--resume {str(resume_path)!r} is a {run_lib} run; --lib {r.lib} cannot continue it")
    defaulted = r.lib is None and run_lib is None
    lib = r.lib or run_lib or default_lib(r.algo)
    run_residual = r.residual if resume_cfg is None else resume_cfg.residual
    note = ""  # why a residual run trains with another library than its algorithm's default
    if defaulted and lib == "sbx" and run_residual:
        lib, note = "sb3", f"{r.algo.upper()} trains with SB3 here: SBX has no residual agents"
    check_lib(lib, r.algo, hp, run_residual, defaulted=defaulted)
    return lib, note


def _resolve_validation(r: RunRequest, resume_cfg: RunConfig | None) -> tuple[int, int, int, int]:
    """The seed and the validation settings: the command line's, else a resumed run's own (its
    validation goes on as it was), else the defaults."""

    def own(given: Any, key: str, default: Any) -> Any:
        return given if given is not None else getattr(resume_cfg, key) if resume_cfg is not None else default

    seed = _check_seed(own(r.seed, "seed", 0))
    eval_freq = own(r.eval_freq, "eval_freq", EVAL_DEFAULTS["eval_freq"])
    eval_scenarios = own(r.eval_scenarios, "eval_scenarios", EVAL_DEFAULTS["eval_scenarios"])
    select_last = own(r.select_last, "select_last", SELECT_LAST)
    check_eval_scenarios(eval_scenarios)  # a resumed run's own too: the suites may have shrunk since
    return seed, eval_freq, eval_scenarios, select_last


def _resumed_terms(cfg: RunConfig, path: Path, given: dict[str, Any] | None) -> dict[str, Any]:
    """What a resumed run learned from besides the env's reward and SB3's settings: its own
    training-only terms, which the command line may repeat but not contradict."""
    out = {}
    for key, off in _KEPT_ON_RESUME.items():
        have = cfg.hyperparams.get(key, off)
        asked = (given or {}).get(key)
        if asked is not None and not _same(asked, have):
            raise TrainError(
                f"--resume {str(path)!r}: the run was trained with {key} = {have!r}; "
                f"--hyperparams {key}={asked!r} contradicts it (leave it out to continue with the run's own)"
            )
        out[key] = have
    return out


def _resolve_env(settings: dict[str, Any], hp: dict[str, Any], resume_cfg: RunConfig | None):
    """The task, the env settings (the task's, then the algorithm's YAML's as in rl-zoo, then the
    command line's; a resumed run keeps exactly those it recorded) and the residual base and scale."""
    yaml_env = dict(hp.pop("env_kwargs", None) or {})
    task = settings["task"] or "default"
    given_env = dict(settings["env_kwargs"] or {})
    env_kwargs = (task_settings(task) | yaml_env if resume_cfg is None else {}) | given_env
    residual, scale = settings["residual"], settings["residual_scale"]
    if scale is not None and not residual:
        raise TrainError(
            f"--residual-scale {scale!r} without --residual: it scales a residual agent's "
            f"correction (give --residual, one of {', '.join(RESIDUAL_BASES)}; or leave it out)"
        )
    try:
        spec = ResidualSpec.of(residual, scale)
    except ValueError as exc:
        raise TrainError(str(exc)) from None
    overrides = yaml_env | given_env if resume_cfg is None else resume_cfg.env_overrides
    return task, env_kwargs, overrides, spec


def _training_terms(hp: dict[str, Any]) -> dict[str, Any]:
    """Take this project's own settings out of ``hp`` (what is left is the algorithm's): the
    normalisation, the exploration noise, the training-only reward terms and actor options."""
    norm = hp.pop("normalize", False)
    for key in REMOVED_OPTIONS:  # checked (check_hyperparams) to be off
        hp.pop(key, None)
    return {
        "normalize": norm if isinstance(norm, bool) else True,
        "norm_kwargs": {} if isinstance(norm, bool) else _normalize_kwargs(norm),
        "noise_type": hp.pop("noise_type", None),
        "noise_std": float(hp.pop("noise_std", 0.1)),
        "residual_log_std": float(hp.pop("residual_log_std", -3.0)),
        "reward_terms": {key: float(hp.pop(key, 0.0)) for key in _REWARD_TERMS},
        "actor_options": {key: hp.pop(key, off) for key, off in _ACTOR_OPTIONS.items()},  # checked on load
    }


def _check_training_terms(
    algo: str,
    terms: dict[str, Any],
    residual: str | None,
    task_config: TaskConfig,
    given: dict[str, Any] | None,
    resume_cfg: RunConfig | None,
) -> str:
    """Refuse a term where it means nothing; the YAML's trim-offset penalty, a plain agent's
    control weight, is left out (``terms`` changed) for a residual agent or absolute commands,
    and the returned note says why ("" where nothing was left out)."""
    weights = terms["reward_terms"]
    if weights["residual_penalty"] and not residual:
        raise TrainError(
            f"residual_penalty = {weights['residual_penalty']!r} without --residual: it penalises a residual agent's "
            f"correction (give --residual, one of {', '.join(RESIDUAL_BASES)}; or leave it out)"
        )
    left_out, penalty, mode = "", weights["trim_offset_penalty"], task_config.action_mode
    if penalty and "trim_offset_penalty" not in (given or {}) and resume_cfg is None:
        if residual or mode != "trim_offset":
            why = f"--residual {residual}" if residual else f"action_mode = {mode!r}"
            left_out = (
                f"the YAML's trim_offset_penalty charges a plain agent's offset from the trim; with {why} "
                "the run trains without it"
            )
            penalty = weights["trim_offset_penalty"] = 0.0
    if penalty and residual:
        raise TrainError(
            f"trim_offset_penalty = {penalty!r} with --residual {residual}: a residual agent's "
            "action is a correction to its base, not an offset from the trim (use residual_penalty, or leave it out)"
        )
    if penalty and mode != "trim_offset":
        raise TrainError(
            f"trim_offset_penalty = {penalty!r} with action_mode = {mode!r}: it "
            "charges the action as an offset from the trim, which it is only with action_mode = 'trim_offset'"
        )
    warmup = terms["actor_options"]["critic_warmup"]
    if warmup and algo not in _OFF_POLICY:
        raise TrainError(
            f"critic_warmup = {warmup!r} for {algo.upper()}: it is an option of the "
            f"off-policy actors ({', '.join(sorted(_OFF_POLICY))}); leave it out"
        )
    return left_out


def _step_warnings(algo: str, lib: str, hp: dict[str, Any], steps: int, n_envs: int, eval_freq: int) -> list[str]:
    """What the run will do otherwise than asked: no gradient step, a rounded step count, a
    validation beyond the run's end."""
    out = []
    starts = hp.get("learning_starts", 100 if algo in _OFF_POLICY else 0)
    if algo in _OFF_POLICY and starts >= steps:
        out.append(
            f"learning_starts = {starts} >= --total-timesteps {steps}: {algo.upper()} makes no gradient step, "
            "so the saved model is untrained (lower learning_starts with --hyperparams, or train longer)"
        )
    if algo not in _OFF_POLICY:  # SB3's on-policy algorithms learn in whole rollouts
        rollout = int(
            hp.get("n_steps", inspect.signature(algo_class(algo, lib).__init__).parameters["n_steps"].default)
        )
        batch = rollout * n_envs
        trained = -(-steps // batch) * batch
        if trained != steps:
            out.append(
                f"{algo.upper()} learns in rollouts of n_steps x n_envs = {rollout} x {n_envs} = {batch:,} steps: "
                f"--total-timesteps {steps:,} trains {trained:,}"
            )
        if trained < int(eval_freq):
            out.append(
                f"--eval-freq {int(eval_freq):,} is beyond the run's {trained:,} steps: validation scores the "
                "untrained and the final model only, and best/ is the better of the two"
            )
    return out


def build_env(setup: RunSetup):
    """The training env: the batched env through SB3's adapter, the residual wrapper, the
    VecMonitor, the training-only reward terms outside it, then VecNormalize (a resumed run's
    statistics restored). Returns ``(venv, vecnorm)``; vecnorm is None without normalisation."""
    from stable_baselines3.common.utils import set_random_seed

    cfg = setup.config
    set_random_seed(cfg.seed)
    venv = _make_env(cfg.n_envs, cfg.env_kwargs, cfg.seed, cfg.residual_spec)
    if any(w > 0.0 for w in setup.reward_terms.values()):
        from .shaping import with_reward_terms

        gamma = float(setup.model_kwargs.get("gamma", 0.99))
        venv = with_reward_terms(venv, setup.reward_terms, gamma, setup.task_config)
    if not cfg.normalize:
        return venv, None
    from stable_baselines3.common.vec_env import VecNormalize

    stats_file = None if setup.resume_path is None else setup.resume_path.parent / NORM_FILE
    if stats_file is not None and stats_file.is_file():
        try:
            vecnorm = to_vecnormalize(load_stats(stats_file, venv.observation_space.shape[0]), venv)
        except PolicyError as exc:
            venv.close()
            raise TrainError(f"--resume {str(setup.resume_path)!r}: {exc}") from exc
    else:
        vecnorm = VecNormalize(venv, **setup.norm_kwargs)
    return vecnorm, vecnorm


def with_fused_adam(algo: str, lib: str, model_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``model_kwargs`` with torch's fused Adam for an SB3 model whose policy has no optimizer
    settings of its own. SB3's Adam on the CPU updates each parameter tensor in turn, in Python;
    the fused one makes Adam's update for all of them in one kernel. At these network sizes that
    loop is about a tenth of SAC's gradient step (docs/performance.md). A2C's RMSprop and SBX's
    optax are left as they are."""
    policy_kwargs = dict(model_kwargs.get("policy_kwargs") or {})
    if lib != "sb3" or algo == "a2c" or {"optimizer_class", "optimizer_kwargs"} & policy_kwargs.keys():
        return model_kwargs
    return {**model_kwargs, "policy_kwargs": {**policy_kwargs, "optimizer_kwargs": {"fused": True}}}


def build_model(setup: RunSetup, venv):
    """A new model of the run's algorithm on ``venv`` (a residual agent's output layer zeroed),
    or the resumed one; a TrainError (and the env closed) if the algorithm refuses the settings."""
    cfg = setup.config
    cls = algo_class(cfg.algo, cfg.lib)
    if any(setup.actor_options.values()):
        from .actor import actor_options_class

        cls = actor_options_class(cls)
    extra: dict[str, Any] = {}
    if setup.noise_type == "normal" and cfg.algo in ("td3", "ddpg"):
        from stable_baselines3.common.noise import NormalActionNoise

        std = setup.noise_std * (0.1 if cfg.residual else 1.0)
        extra["action_noise"] = NormalActionNoise(np.zeros(6), np.full(6, std))
    tb = str(setup.run_dir / "tb")
    try:  # SB3 checks some hyperparameters only here (and some types only in learn)
        if setup.resume_path is not None:
            model = load_model(
                cls,
                setup.resume_path,
                hyperparams=cfg.hyperparams,
                seed=cfg.seed,
                trust=setup.trust_model,
                env=venv,
                device=setup.device,
                tensorboard_log=tb,
                **extra,
            )
            if cfg.algo in _OFF_POLICY:
                # the replay buffer is not saved with the model: SB3 compares learning_starts with the
                # step count, so a resumed run would take gradient steps at once on the first few
                # transitions, and a resumed SAC's policy collapsed that way.
                # Fill the run's own learning_starts transitions again before learning (kept apart,
                # so that a second resume does not add the first one's offset).
                own = int(getattr(model, "learning_starts_per_leg", model.learning_starts))
                model.learning_starts_per_leg = own
                model.learning_starts = model.num_timesteps + own
        else:
            model = cls(
                cfg.policy,
                venv,
                seed=cfg.seed,
                device=setup.device,
                tensorboard_log=tb,
                verbose=setup.verbose,
                **extra,
                **with_fused_adam(cfg.algo, cfg.lib, setup.model_kwargs),
            )
            if cfg.residual:
                from .residual import zero_init_output

                zero_init_output(model, setup.residual_log_std)
        for key, value in setup.actor_options.items():
            if value:
                setattr(model, key, value)
    except (ValueError, TypeError, AssertionError, KeyError) as exc:
        venv.close()
        raise TrainError(
            f"{cfg.algo.upper()} refused the hyperparameters {setup.given_hyperparams or {}}: {exc!r}"
        ) from exc
    return model


def make_callbacks(setup: RunSetup, model, vecnorm) -> list:
    """Validation (eval.csv, best/) and, with ``checkpoint_freq``, checkpoints: each saves a
    model folder of the run's form."""
    from stable_baselines3.common.callbacks import CheckpointCallback

    from .callbacks import ValidationCallback

    cfg, run_dir = setup.config, setup.run_dir
    callbacks = [
        ValidationCallback(
            run_dir,
            cfg.eval_freq,
            cfg.eval_scenarios,
            lambda: _LiveAgent(model, vecnorm, cfg.residual_spec),
            lambda folder: _save_folder(folder, model, vecnorm, cfg),
            setup.validation_env_kwargs,
            # a line per score, on a terminal too (above the progress bar): a run silent for 20 minutes
            # but for its bar tells its user nothing of how it learns
            verbose=max(setup.verbose, 1),
            suite=cfg.validation_suite,
            keep_last=cfg.select_last,
        )
    ]
    if setup.checkpoint_freq:

        class _Checkpoint(CheckpointCallback):
            def _on_step(self) -> bool:
                if self.n_calls % self.save_freq == 0:
                    _save_folder(run_dir / "checkpoints" / f"step_{self.num_timesteps}", model, vecnorm, cfg)
                return True

        callbacks.append(_Checkpoint(max(1, setup.checkpoint_freq // cfg.n_envs), str(run_dir / "checkpoints")))
    return callbacks


def run(setup: RunSetup, model, venv, vecnorm, callbacks: list) -> Path:
    """Learn, then save the run's final folder: after Ctrl-C or SIGTERM too (marked
    ``interrupted``, and :class:`Interrupted` raised after the save), with a second signal
    during the save ignored so that the run is never left half-written."""
    from stable_baselines3.common.callbacks import CallbackList

    cfg, run_dir = setup.config, setup.run_dir
    interrupted = False
    stopped_by = [signal.SIGINT]
    winner, selection = None, None

    def _terminate(signum, frame):  # SIGTERM (a scheduler, kill) ends training like Ctrl-C
        stopped_by[0] = signal.SIGTERM
        raise KeyboardInterrupt

    # signal handlers belong to the main thread (a Ray task or a caller's thread keeps its own)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    t_learn = time.perf_counter()
    try:
        model.learn(
            total_timesteps=cfg.total_timesteps,
            callback=CallbackList(callbacks),
            progress_bar=setup.progress_bar,
            reset_num_timesteps=setup.resume_path is None,
        )
        callbacks[0].finish()  # the learning curve always ends with the final model's score
        winner, selection = _final_selection(setup)
    except (KeyboardInterrupt, SystemError) as exc:
        # a signal whose handler ran inside compiled code (numba calls back into Python to load a
        # cached kernel's constants) surfaces as a SystemError caused by the KeyboardInterrupt
        if not (isinstance(exc, KeyboardInterrupt) or isinstance(exc.__cause__, KeyboardInterrupt)):
            raise
        interrupted = True
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
    try:  # a second signal while saving must not leave a half-written run
        if main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        wall = round(time.perf_counter() - t_learn, 1)  # the cost to train, validation included
        # a resumed run's whole cost: the earlier legs' (as their configs say) and this one's; unknown
        # (None) when the run resumed was itself resumed and recorded no total (scripts/leaderboard.py
        # then follows the resumed_from chain)
        earlier: float | None = 0.0
        if setup.resume_cfg is not None:
            earlier = setup.resume_cfg.train_wall_total_s
            if earlier is None and not setup.resume_cfg.resumed_from:
                earlier = setup.resume_cfg.train_wall_s
        total = None if earlier is None else round(earlier + wall, 1)
        final = cfg.replace(interrupted=interrupted, train_wall_s=wall, train_wall_total_s=total)
        _save_folder(run_dir, model, vecnorm, final)
        if winner is not None and selection is not None:
            replace_best(run_dir, winner, selection, final.replace(timesteps_done=int(model.num_timesteps)))
        shutil.rmtree(run_dir / CANDIDATES, ignore_errors=True)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
    venv.close()
    if interrupted:
        raise Interrupted(run_dir, int(stopped_by[0]))
    return run_dir


def _final_selection(setup: RunSetup) -> tuple[Path | None, list[dict[str, Any]] | None]:
    """With ``select_last``: the winner of the last validated models and the running best on
    the whole validation suite, and the rows of ``selection.csv`` (agents/selection.py)."""
    cfg, run_dir = setup.config, setup.run_dir
    if not cfg.select_last:
        return None, None
    suite = cfg.validation_suite or "validation"
    print(f"[select] scoring the last {cfg.select_last} validated models on the whole {suite} suite...", flush=True)
    try:
        pool = select_pool(run_dir, run_dir / CANDIDATES, cfg.select_last)
        winner, rows = select_best(pool, cfg.validation_suite or "validation", setup.validation_env_kwargs)
    except Exception as exc:  # the trained model is saved whatever the selection does; best/ stays as it was
        print(f"train.py: warning: the final selection failed, best/ is the best score during training: {exc!r}")
        return None, None
    chosen = next(r for r in rows if r["chosen"])  # said on a terminal too: which model best/ holds, and why
    print(
        f"[select] best/ is the model of {chosen['timesteps']} steps: survival "
        f"{survival_text(chosen['survival'])}, score {chosen['score']:.1f} over {chosen['scenarios']} "
        f"{chosen['suite']} scenarios ({len(rows)} candidates)",
        flush=True,
    )
    return winner, rows


def train(algo: str, **settings: Any) -> Path:
    """Train and return the run folder (see the module docstring); ``settings`` are
    :func:`resolve_settings`' keyword arguments.

    ``seed``, ``env_kwargs``, ``residual``, ``residual_scale`` and ``lib`` left as None take
    the defaults (seed 0, SB3), or the resumed run's own settings with ``resume``. Every input is
    checked, and the model built, before the run folder is made: a bad request leaves
    nothing behind. The stages, as rl-zoo's ExperimentManager splits them:
    :func:`resolve_settings`, :func:`build_env`, :func:`build_model`, :func:`make_callbacks`
    and :func:`run`.
    """
    setup = resolve_settings(algo, **settings)
    venv, vecnorm = build_env(setup)
    model = build_model(setup, venv)
    setup.run_dir.mkdir(parents=True)
    print(f"train.py: run folder {setup.run_dir}", flush=True)  # first, so that a log names the run at once
    for w in setup.config.warnings:
        print(f"train.py: warning: {w}", file=sys.stderr)
    setup.config.write(setup.run_dir)
    return run(setup, model, venv, vecnorm, make_callbacks(setup, model, vecnorm))
