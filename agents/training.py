"""Train SB3 agents on FaultAircraft-v0 (the logic behind ``train.py``).

Every run writes to its own folder ``LOG_DIR/ALGO_YYYYmmdd-HHMMSS_sSEED``:

- ``model.zip``, ``vecnormalize.pkl`` (if observations are normalised) and ``config.json``
  (algorithm, resolved hyperparameters, env settings, residual set-up, seed, command
  line, package versions): a model folder that ``evaluate.py --policy .../model.zip`` loads;
- ``best/`` (the best model on the validation suite) and ``checkpoints/step_N/``, each a
  model folder of the same form, and ``eval.csv`` (the learning curve);
- ``tb/`` TensorBoard logs.

Training seeds must lie below ``EVAL_SEED_MIN`` (1e9): the evaluation suites' seeds are
never seen in training.
"""

from __future__ import annotations

import copy
import datetime as dt
import inspect
import json
import platform
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from baselines import PolicyError
from fault_aircraft_env import ENV_ID, __version__
from fault_aircraft_env.atomic import atomic_open, atomic_write_json
from fault_aircraft_env.suites import EVAL_SEED_MIN
from fault_aircraft_env.task import TaskConfig

from .loading import ALGOS, AgentPolicy, algo_class
from .residual import ResidualVecEnv, zero_init_output

__all__ = ["TrainError", "load_hyperparams", "parse_overrides", "train"]

HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"
# keys the YAML files may hold that are ours, not the algorithm's
_OWN_KEYS = {
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "normalize_kwargs",
    "noise_type",
    "noise_std",
    "residual_log_std",
}
_OFF_POLICY = {"sac", "td3", "tqc", "ddpg"}


class TrainError(ValueError):
    """A bad training request: unknown algorithm or hyperparameter, bad resume path, ..."""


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
    """The algorithm's YAML entry for FaultAircraft-v0, with overrides; unknown keys are errors."""
    if algo not in ALGOS:
        raise TrainError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    doc = yaml.safe_load((HYPERPARAMS_DIR / f"{algo}.yml").read_text())
    hp = dict(doc[ENV_ID]) | dict(overrides or {})
    allowed = set(inspect.signature(algo_class(algo).__init__).parameters) - {"self", "env", "policy"}
    bad = sorted(k for k in hp if k not in allowed | _OWN_KEYS)
    if bad:
        raise TrainError(
            f"hyperparameter(s) {bad} are not taken by {algo.upper()}; it takes: "
            f"{', '.join(sorted(allowed | _OWN_KEYS))}"
        )
    return hp


def _schedule(value: Any) -> Any:
    """rl-zoo's ``lin_X``: linear decay from X to 0 over training."""
    if isinstance(value, str) and value.startswith("lin_"):
        start = float(value[4:])
        return lambda progress: progress * start
    return value


def _make_env(n_envs: int, env_kwargs: dict[str, Any], seed: int, residual: str | None, scale: float):
    from stable_baselines3.common.vec_env import VecMonitor

    from .vec_env import make_sb3_vec_env

    venv = make_sb3_vec_env(n_envs, env_kwargs)
    venv.seed(seed)
    if residual:
        venv = ResidualVecEnv(venv, residual, scale)
    return VecMonitor(venv)


def _save_folder(folder: Path, model, vecnorm, config: dict[str, Any]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with atomic_open(folder / "model.zip", "wb") as fh:
        model.save(fh)
    if vecnorm is not None:
        import pickle

        with atomic_open(folder / "vecnormalize.pkl", "wb") as fh:
            pickle.dump(vecnorm, fh)
    atomic_write_json(folder / "config.json", config | {"timesteps_done": int(model.num_timesteps)})


class _LiveAgent:
    """The model being trained, as a ``predict`` policy for the validation callback."""

    def __init__(self, model, vecnorm, residual: str | None, scale: float):
        self.model, self.vecnorm, self.residual, self.scale = model, vecnorm, residual, scale

    def for_env(self, env) -> AgentPolicy:
        from baselines import make_policy

        rms = None if self.vecnorm is None else copy.deepcopy(self.vecnorm.obs_rms)
        base = make_policy(self.residual, env) if self.residual else None
        clip = 10.0 if self.vecnorm is None else self.vecnorm.clip_obs
        eps = 1e-8 if self.vecnorm is None else self.vecnorm.epsilon
        return AgentPolicy(self.model, rms, clip, eps, base, self.scale)


def _check_resume(path: str | None, algo: str) -> Path | None:
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        p = p / "model.zip"
    if not p.is_file():
        raise TrainError(f"--resume {path!r}: no such model file")
    cfg_file = p.parent / "config.json"
    if cfg_file.is_file():
        try:
            cfg = json.loads(cfg_file.read_text())
        except json.JSONDecodeError as exc:
            raise TrainError(f"--resume {path!r}: config.json is corrupt: {exc}") from exc
        if cfg.get("algo") != algo:
            raise TrainError(f"--resume {path!r} is a {cfg.get('algo')!r} run, not {algo!r}")
    from .loading import load_agent

    try:
        load_agent(p, algo=algo, check_only=True)
    except PolicyError as exc:
        raise TrainError(f"--resume {path!r}: {exc}") from exc
    return p


def train(
    algo: str,
    total_timesteps: int | None = None,
    seed: int = 0,
    n_envs: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    hyperparams: dict[str, Any] | None = None,
    device: str = "cpu",
    log_dir: str | Path = "runs",
    resume: str | None = None,
    residual: str | None = None,
    residual_scale: float = 0.1,
    eval_freq: int = 50_000,
    eval_scenarios: int = 10,
    checkpoint_freq: int = 0,
    progress_bar: bool = False,
    argv: list[str] | None = None,
    verbose: int = 0,
) -> Path:
    """Train and return the run folder (see the module docstring)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < EVAL_SEED_MIN:
        raise TrainError(
            f"--seed {seed!r}: training seeds must be integers in [0, {EVAL_SEED_MIN}); "
            "higher seeds belong to the evaluation suites"
        )
    hyperparams = copy.deepcopy(hyperparams)
    hp = copy.deepcopy(load_hyperparams(algo, hyperparams))  # SB3 mutates policy_kwargs in place
    env_kwargs = dict(env_kwargs or {})
    TaskConfig.from_kwargs(env_kwargs)  # fail now, naming the setting, not inside the first reset
    if residual not in (None, "lqr", "sdre"):
        raise TrainError(f"--residual {residual!r}: choose lqr or sdre")
    resume_path = _check_resume(resume, algo)
    n_envs = int(n_envs or hp.pop("n_envs", 1))
    hp.pop("n_envs", None)
    steps = int(total_timesteps or hp.pop("n_timesteps"))
    hp.pop("n_timesteps", None)
    normalize = bool(hp.pop("normalize", False))
    norm_kwargs = dict(hp.pop("normalize_kwargs", {}) or {})
    noise_type, noise_std = hp.pop("noise_type", None), float(hp.pop("noise_std", 0.1))
    residual_log_std = float(hp.pop("residual_log_std", -3.0))
    policy = hp.pop("policy", "MlpPolicy")
    hp = {k: _schedule(v) for k, v in hp.items()}

    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(log_dir) / f"{algo}{'_res-' + residual if residual else ''}_{stamp}_s{seed}"
    k = 1
    while run_dir.exists():
        run_dir = run_dir.with_name(f"{run_dir.name}-{k}")
        k += 1
    run_dir.mkdir(parents=True)

    import stable_baselines3
    import torch
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    set_random_seed(seed)
    venv = _make_env(n_envs, env_kwargs, seed, residual, residual_scale)
    vecnorm = None
    if normalize:
        if resume_path is not None and (resume_path.parent / "vecnormalize.pkl").is_file():
            vecnorm = VecNormalize.load(str(resume_path.parent / "vecnormalize.pkl"), venv)
        else:
            vecnorm = VecNormalize(venv, **norm_kwargs)
        venv = vecnorm
    cls = algo_class(algo)
    extra: dict[str, Any] = {}
    if noise_type == "normal" and algo in ("td3", "ddpg"):
        from stable_baselines3.common.noise import NormalActionNoise

        std = noise_std * (0.1 if residual else 1.0)
        extra["action_noise"] = NormalActionNoise(np.zeros(6), np.full(6, std))
    if resume_path is not None:
        model = cls.load(resume_path, env=venv, device=device, tensorboard_log=str(run_dir / "tb"), **extra)
    else:
        model = cls(
            policy, venv, seed=seed, device=device, tensorboard_log=str(run_dir / "tb"), verbose=verbose, **extra, **hp
        )
        if residual:
            zero_init_output(model, residual_log_std)
    command = "python train.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    config = {
        "algo": algo,
        "env_id": ENV_ID,
        "env_kwargs": env_kwargs,
        "n_envs": n_envs,
        "seed": seed,
        "total_timesteps": steps,
        "policy": policy,
        "hyperparams": load_hyperparams(algo, copy.deepcopy(hyperparams)),
        "normalize": normalize,
        "residual": residual,
        "residual_scale": residual_scale if residual else None,
        "command": command,
        "package_version": __version__,
        "sb3_version": stable_baselines3.__version__,
        "torch_version": torch.__version__,
        "python": platform.python_version(),
        "resumed_from": None if resume_path is None else str(resume_path),
    }
    atomic_write_json(run_dir / "config.json", config)

    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    from .callbacks import ValidationCallback

    callbacks = [
        ValidationCallback(
            run_dir,
            eval_freq,
            eval_scenarios,
            lambda: _LiveAgent(model, vecnorm, residual, residual_scale),
            lambda folder: _save_folder(folder, model, vecnorm, config),
            env_kwargs,
            verbose=verbose,
        )
    ]
    if checkpoint_freq:

        class _Checkpoint(CheckpointCallback):
            def _on_step(self) -> bool:
                if self.n_calls % self.save_freq == 0:
                    _save_folder(run_dir / "checkpoints" / f"step_{self.num_timesteps}", model, vecnorm, config)
                return True

        callbacks.append(_Checkpoint(max(1, checkpoint_freq // n_envs), str(run_dir / "checkpoints")))
    interrupted = False
    try:
        model.learn(
            total_timesteps=steps,
            callback=CallbackList(callbacks),
            progress_bar=progress_bar,
            reset_num_timesteps=resume_path is None,
        )
    except KeyboardInterrupt:
        interrupted = True
    _save_folder(run_dir, model, vecnorm, config | {"interrupted": interrupted})
    venv.close()
    if interrupted:
        raise KeyboardInterrupt(str(run_dir))
    return run_dir
