"""Observation and return normalization statistics as JSON, not pickle.

SB3 stores ``VecNormalize`` with pickle, and unpickling a file can run arbitrary code. This
project's run folders hold the same statistics as ``normalization.json`` (running mean,
variance and count of the observations and returns, and the VecNormalize settings), which
loads without executing anything. Model archives themselves (``model.zip``) are SB3's format
and may still hold pickled objects: load only models you trust.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from fault_aircraft_env.atomic import atomic_write_json

from .errors import ConfigError

__all__ = ["FILE_NAME", "NormStats", "load_stats", "save_stats", "to_vecnormalize"]

FILE_NAME = "normalization.json"
_SETTINGS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")


class NormStats:
    """Running statistics of a ``VecNormalize`` (obs and return), with its settings."""

    def __init__(self, obs_mean, obs_var, obs_count, ret_mean, ret_var, ret_count, settings: dict[str, Any]):
        self.obs_mean = np.asarray(obs_mean, dtype=np.float64)
        self.obs_var = np.asarray(obs_var, dtype=np.float64)
        self.obs_count = float(obs_count)
        self.ret_mean = np.asarray(ret_mean, dtype=np.float64)
        self.ret_var = np.asarray(ret_var, dtype=np.float64)
        self.ret_count = float(ret_count)
        self.settings = dict(settings)

    @property
    def clip_obs(self) -> float:
        return float(self.settings["clip_obs"])

    @property
    def epsilon(self) -> float:
        return float(self.settings["epsilon"])

    @classmethod
    def from_vecnormalize(cls, vn) -> NormStats:
        return cls(
            vn.obs_rms.mean,
            vn.obs_rms.var,
            vn.obs_rms.count,
            vn.ret_rms.mean,
            vn.ret_rms.var,
            vn.ret_rms.count,
            {k: getattr(vn, k) for k in _SETTINGS},
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "format": "fault-aircraft-env normalization v1",
            "obs": {"mean": self.obs_mean.tolist(), "var": self.obs_var.tolist(), "count": self.obs_count},
            "return": {"mean": self.ret_mean.tolist(), "var": self.ret_var.tolist(), "count": self.ret_count},
            "settings": {
                k: (bool(v) if isinstance(v, bool | np.bool_) else float(v)) for k, v in self.settings.items()
            },
        }


def _plain(v: Any) -> bool | float:
    return bool(v) if isinstance(v, bool | np.bool_) else float(v)


def save_stats(folder: Path, vn) -> None:
    """Write ``folder/normalization.json`` from a VecNormalize, atomically."""
    atomic_write_json(Path(folder) / FILE_NAME, NormStats.from_vecnormalize(vn).to_json())


def load_stats(path: Path, n_obs: int) -> NormStats:
    """Read and check a ``normalization.json``; a ConfigError that names what is wrong."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        obs, ret, settings = doc["obs"], doc["return"], doc["settings"]
        stats = NormStats(obs["mean"], obs["var"], obs["count"], ret["mean"], ret["var"], ret["count"], dict(settings))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"normalization statistics {str(path)!r} are unreadable or incomplete: {exc!r}") from None
    if stats.obs_mean.shape != (n_obs,) or stats.obs_var.shape != (n_obs,):
        raise ConfigError(f"{str(path)!r} holds statistics for {stats.obs_mean.shape} observations, not ({n_obs},)")
    if set(stats.settings) != set(_SETTINGS):
        raise ConfigError(f"{str(path)!r}: settings must be exactly {list(_SETTINGS)}, got {sorted(stats.settings)}")
    finite = [stats.obs_mean, stats.obs_var, stats.ret_mean, stats.ret_var]
    if not all(np.all(np.isfinite(a)) for a in finite) or np.any(stats.obs_var < 0) or np.any(stats.ret_var < 0):
        raise ConfigError(f"{str(path)!r} holds non-finite or negative statistics")
    if not (math.isfinite(stats.clip_obs) and stats.clip_obs > 0 and stats.epsilon > 0):
        raise ConfigError(f"{str(path)!r}: clip_obs and epsilon must be positive")
    return stats


def to_vecnormalize(stats: NormStats, venv):
    """A VecNormalize around ``venv`` carrying these statistics (for ``--resume``)."""
    from stable_baselines3.common.vec_env import VecNormalize

    s = stats.settings
    vn = VecNormalize(
        venv,
        norm_obs=bool(s["norm_obs"]),
        norm_reward=bool(s["norm_reward"]),
        clip_obs=s["clip_obs"],
        clip_reward=s["clip_reward"],
        gamma=s["gamma"],
        epsilon=s["epsilon"],
    )
    vn.obs_rms.mean, vn.obs_rms.var, vn.obs_rms.count = stats.obs_mean.copy(), stats.obs_var.copy(), stats.obs_count
    vn.ret_rms.mean, vn.ret_rms.var, vn.ret_rms.count = stats.ret_mean.copy(), stats.ret_var.copy(), stats.ret_count
    return vn
