"""Load a trained run for evaluation: the SB3 model, its VecNormalize statistics, its env
settings and (for residual agents) its base controller.

A run folder written by ``train.py`` holds ``model.zip`` (and ``best_model.zip``),
``config.json`` (algorithm, env settings, residual set-up, seed, command, version) and,
if observations were normalised, ``vecnormalize.pkl``. Loading checks that the
evaluation env means the same by its observations and actions as the training env did.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from baselines import PolicyError, make_policy

__all__ = ["ALGOS", "SEMANTIC_ENV_KEYS", "AgentPolicy", "algo_class", "load_agent"]

ALGOS = ("sac", "ppo", "td3", "tqc", "a2c", "ddpg")
# settings that change what an observation or action means: training and evaluation must agree
SEMANTIC_ENV_KEYS = ("action_mode", "control_hz", "substep_s", "aircraft", "detection")


def algo_class(name: str):
    """The SB3 (or sb3-contrib) class of an algorithm name."""
    name = name.lower()
    if name not in ALGOS:
        raise PolicyError(f"unknown algorithm {name!r}; choose from {', '.join(ALGOS)}")
    if name == "tqc":
        from sb3_contrib import TQC

        return TQC
    import stable_baselines3 as sb3

    return getattr(sb3, name.upper())


def _run_config(path: Path) -> dict[str, Any] | None:
    cfg = path.parent / "config.json"
    if not cfg.is_file():
        return None
    try:
        return json.loads(cfg.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise PolicyError(f"run config {str(cfg)!r} is not valid JSON: {exc}") from exc


class AgentPolicy:
    """A trained agent behind the ``predict`` protocol: normalises observations with the
    training statistics and, for a residual agent, adds its scaled output to the base
    controller's action."""

    oracle = False

    def __init__(
        self,
        model,
        obs_rms=None,
        clip_obs: float = 10.0,
        epsilon: float = 1e-8,
        base=None,
        residual_scale: float = 0.0,
        name: str = "agent",
    ):
        self.model = model
        self.obs_rms = obs_rms
        self.clip_obs = clip_obs
        self.epsilon = epsilon
        self.base = base
        self.residual_scale = residual_scale
        self.name = name
        self.diagnostics = getattr(base, "diagnostics", [])

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        return np.clip(
            (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon), -self.clip_obs, self.clip_obs
        ).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float32)
        a, state = self.model.predict(
            self.normalize(obs), state=state, episode_start=episode_start, deterministic=deterministic
        )
        if self.base is not None:
            b, _ = self.base.predict(obs, episode_start=episode_start)
            a = np.clip(b + self.residual_scale * a, -1.0, 1.0).astype(np.float32)
        return a, state


_MODELS: dict[tuple[str, float, str], Any] = {}  # (path, mtime, algo) -> model, per process


def _load_model(cls, name: str, path: Path):
    """Load once per process: evaluation builds a policy per episode, and reloading the
    archive each time dominated its run time. The weights never change, so neither do results."""
    key = (str(path.resolve()), path.stat().st_mtime, name)
    if key not in _MODELS:
        import torch

        torch.set_num_threads(1)  # per-step inference of a small MLP; parallel workers must not oversubscribe
        _MODELS[key] = cls.load(path, device="cpu")
    return _MODELS[key]


def load_agent(path: str | Path, algo: str | None = None, env: Any = None, check_only: bool = False):
    """Load a model .zip (see the module docstring).

    Raises
    ------
    PolicyError
        Missing or corrupt file, unknown algorithm, or an env whose settings disagree
        with the training env's (naming the setting).
    """
    path = Path(path)
    if not path.is_file():
        raise PolicyError(f"model file {str(path)!r} does not exist")
    if not zipfile.is_zipfile(path):
        raise PolicyError(f"model file {str(path)!r} is not an SB3 model (not a zip archive)")
    cfg = _run_config(path)
    name = algo or (cfg or {}).get("algo")
    if name is None:
        raise PolicyError(f"cannot tell the algorithm of {str(path)!r}: its folder has no config.json; pass --algo")
    cls = algo_class(name)
    try:  # a check (train.py --resume) must not touch the process's torch threads or cache
        model = cls.load(path, device="cpu") if check_only else _load_model(cls, name, path)
    except Exception as exc:  # SB3 raises many types for damaged archives
        raise PolicyError(f"model file {str(path)!r} could not be loaded as {name.upper()}: {exc}") from exc
    if check_only and env is None:
        return None
    obs_rms, clip_obs, eps = None, 10.0, 1e-8
    if cfg and cfg.get("normalize"):
        stats = path.parent / "vecnormalize.pkl"
        if not stats.is_file():
            raise PolicyError(f"run {str(path.parent)!r} normalised observations but vecnormalize.pkl is missing")
        try:
            with stats.open("rb") as fh:
                vn = pickle.load(fh)
        except Exception as exc:
            raise PolicyError(f"{str(stats)!r} is corrupt: {exc}") from exc
        obs_rms, clip_obs, eps = vn.obs_rms, vn.clip_obs, vn.epsilon
    if env is not None:
        _check_env(path, cfg, model, env)
    base = None
    scale = 0.0
    if cfg and cfg.get("residual"):
        base = make_policy(cfg["residual"], env)
        scale = float(cfg.get("residual_scale", 0.1))
    return AgentPolicy(model, obs_rms, clip_obs, eps, base, scale, name=f"{name}:{path}")


def _check_env(path: Path, cfg: dict[str, Any] | None, model, env) -> None:
    from baselines.base import env_setup

    config, _ = env_setup(env)
    shape = getattr(model.observation_space, "shape", None)
    if shape != (len_obs := env_obs_len(env),):
        raise PolicyError(f"model {str(path)!r} expects observations of shape {shape}; this env gives ({len_obs},)")
    if cfg:
        trained = cfg.get("env_kwargs", {})
        for key in SEMANTIC_ENV_KEYS:
            want = trained.get(key, getattr(type(config)(), key))
            have = getattr(config, key)
            if want != have:
                raise PolicyError(
                    f"model {str(path)!r} was trained with {key} = {want!r}, but the evaluation env "
                    f"has {key} = {have!r}; observations or actions would mean something else"
                )


def env_obs_len(env) -> int:
    space = getattr(env, "single_observation_space", None) or env.observation_space
    return int(space.shape[-1])
