"""Load a trained run for evaluation: the SB3 model, its VecNormalize statistics, its env
settings and (for residual agents) its base controller.

A run folder written by ``train.py`` holds ``model.zip``, ``config.json`` (algorithm,
env settings, residual set-up, seed, command, version) and, if observations were
normalised, ``normalization.json`` (JSON: loading it runs no code). Loading refuses an
evaluation env whose observations or actions mean something else than in training
(:data:`SEMANTIC_ENV_KEYS`); other differences (detection timing, ideal actuators,
disturbances, episode length) change the flight, not the meaning, and are recorded in the
policy's ``notes``.

``model.zip`` is SB3's archive, whose pickled entries could run code when unpickled: it is
read without unpickling (``agents/archive.py``), and ``trust_model=True`` (``--trust-model``)
is the old way, for an archive of your own that the safe reader refuses.
"""

from __future__ import annotations

import dataclasses
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from fault_aircraft_env.baselines import PolicyError, make_policy
from fault_aircraft_env.physics import PHYSICS_VERSION

from .algos import ALGOS, DEFAULT_LIBS, LIBS, SBX_ALGOS, SBX_CAPS_ALGOS, algo_class, default_lib
from .archive import load_model
from .options import removed_in_use
from .run_config import RunConfig

__all__ = [
    "ALGOS",
    "DEFAULT_LIBS",
    "LIBS",
    "SBX_ALGOS",
    "SBX_CAPS_ALGOS",
    "SEMANTIC_ENV_KEYS",
    "AgentPolicy",
    "algo_class",
    "default_lib",
    "env_differences",
    "load_agent",
    "run_config",
]

# settings that change what an observation or action means: training and evaluation must agree
# the error integrals in the observation are integrals of error / reward scale, so the first
# three scales are part of what the observation means
SEMANTIC_ENV_KEYS = (
    "action_mode",
    "control_hz",
    "substep_s",
    "aircraft",
    "altitude_scale_m",
    "airspeed_scale_m_s",
    "heading_scale_deg",
)


def run_config(path: Path) -> RunConfig | None:
    """The ``config.json`` beside a model file, checked (:class:`RunConfig`); None if there is none."""
    return RunConfig.read(Path(path).parent)


def env_differences(trained: dict[str, Any], config) -> dict[str, dict[str, Any]]:
    """Task settings in which the evaluation env ``config`` differs from the training env
    (``trained``: the run's ``env_kwargs``): ``{key: {"trained": ..., "evaluated": ...}}``."""
    from fault_aircraft_env.task import TaskConfig

    train_cfg = TaskConfig.from_kwargs(trained)
    out = {}
    for f in dataclasses.fields(TaskConfig):
        a, b = getattr(train_cfg, f.name), getattr(config, f.name)
        if f.name == "substep_s":  # None and the step it stands for are the same setting
            a, b = train_cfg.rk4_step_s, config.rk4_step_s
        if _jsonable(a) != _jsonable(b):
            out[f.name] = {"trained": _jsonable(a), "evaluated": _jsonable(b)}
    return out


def _jsonable(v: Any) -> Any:
    if isinstance(v, tuple | list):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    return v


# the fewest rows a model is asked for at once (AgentPolicy._model_predict); torch's small-batch
# kernels covered up to three rows and JAX's one on the development machine, and
# tests/test_zoo.py checks the bound on the machine it runs on
MIN_ROWS = 4


class AgentPolicy:
    """A trained agent behind the ``predict`` protocol: normalises observations with the
    training statistics and, for a residual agent, combines its scaled output with the base
    controller (``agents.residual.Composition``)."""

    oracle = False

    def __init__(
        self,
        model,
        stats=None,
        base=None,
        residual_scale: float = 0.0,
        name: str = "agent",
        notes=None,
    ):
        self.model = model
        self.stats = stats  # normalization.NormStats, or None
        self.base = base
        self.residual_scale = residual_scale
        self.name = name
        self.notes = dict(notes or {})  # per-policy facts for the evaluator (e.g. env differences)
        self.diagnostics = getattr(base, "diagnostics", [])
        if base is not None:
            from .residual import Composition

            self._composition = Composition(base, residual_scale)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        st = self.stats
        if st is None or not st.settings["norm_obs"]:
            return obs
        return np.clip((obs - st.obs_mean) / np.sqrt(st.obs_var + st.epsilon), -st.clip_obs, st.clip_obs).astype(
            np.float32
        )

    def _model_predict(self, rows: np.ndarray, state, episode_start, deterministic: bool):
        """The model's actions for a batch of rows, padded to ``MIN_ROWS``: torch's and JAX's
        CPU kernels for a few rows are others than for many, and their last digits differ, so
        an agent's action would depend on how many flights share its batch. Padded, a flight
        is flown the same alone, in a batch or in the last chunk of a suite."""
        n = rows.shape[0]
        if n < MIN_ROWS:
            rows = np.concatenate([rows, np.repeat(rows[-1:], MIN_ROWS - n, axis=0)])
            if episode_start is not None:
                starts = np.asarray(episode_start, dtype=bool).reshape(n)
                episode_start = np.concatenate([starts, np.repeat(starts[-1:], MIN_ROWS - n)])
        a, state = self.model.predict(rows, state=state, episode_start=episode_start, deterministic=deterministic)
        return a[:n], state

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs
        if self.base is None:
            a, state = self._model_predict(self.normalize(batch), state, episode_start, deterministic)
            return (a[0] if single else a), state
        starts = np.zeros(batch.shape[0], dtype=bool) if episode_start is None else episode_start
        augmented = self._composition.observe(batch, np.asarray(starts, dtype=bool).reshape(batch.shape[0]))
        # older residual agents saw the observation alone, not their base's action and state
        seen = augmented if self.model.observation_space.shape[0] > batch.shape[1] else batch
        a, state = self._model_predict(self.normalize(seen), state, episode_start, True)
        a = self._composition.act(a)
        return (a[0] if single else a), state


_MODELS: dict[tuple[str, float, str, str, bool], Any] = {}  # (path, mtime, algo, lib, trust) -> model


def _load_model(cls, name: str, path: Path, lib: str, cfg: RunConfig | None, trust: bool):
    """Load once per process: evaluation builds a policy per episode, and reloading the
    archive each time dominated its run time. The weights never change, so neither do results."""
    key = (str(path.resolve()), path.stat().st_mtime, name, lib, trust)
    if key not in _MODELS:
        import torch

        torch.set_num_threads(1)  # per-step inference of a small MLP; parallel workers must not oversubscribe
        _MODELS[key] = _read(cls, path, cfg, trust)
    return _MODELS[key]


def _read(cls, path: Path, cfg: RunConfig | None, trust: bool):
    hyperparams, seed = (cfg.hyperparams, cfg.seed) if cfg else (None, None)
    return load_model(cls, path, hyperparams=hyperparams, seed=seed, trust=trust, device="cpu")


def load_agent(
    path: str | Path,
    algo: str | None = None,
    env: Any = None,
    check_only: bool = False,
    trust_model: bool = False,
    zoo: str | Path | None = None,
):
    """Load a model .zip (see the module docstring), or a shipped agent by name:
    ``"zoo:NAME"`` (its configuration's chosen seed) or ``"zoo:NAME/sK"`` (``agents/zoo.py``).
    ``trust_model``: unpickle the archive's pickled entries, which runs any code they hold.
    ``zoo``: the folder of the zoo's files (default: ``$FAE_ZOO``, else the package's own).

    Raises
    ------
    PolicyError
        Missing or corrupt file, unknown algorithm, an archive that cannot be read without
        unpickling (:class:`agents.archive.UnsafeModelError`), or an env whose settings disagree
        with the training env's (naming the setting).
    """
    if isinstance(path, str) and path.startswith("zoo:"):
        from .zoo_manifest import resolve

        path = resolve(path, zoo)
    path = Path(path)
    if not path.is_file():
        raise PolicyError(f"model file {str(path)!r} does not exist")
    if not zipfile.is_zipfile(path):
        raise PolicyError(f"model file {str(path)!r} is not an SB3 model (not a zip archive)")
    cfg = run_config(path)
    name = algo or (cfg.algo if cfg else None)
    if name is None:
        raise PolicyError(f"cannot tell the algorithm of {str(path)!r}: its folder has no config.json; pass --algo")
    lib = cfg.lib if cfg else "sb3"
    cls = algo_class(name, lib)
    try:  # a check (train.py --resume) must not touch the process's torch threads or cache
        if check_only:
            model = _read(cls, path, cfg, trust_model)
        else:
            model = _load_model(cls, name, path, lib, cfg, trust_model)
    except PolicyError:
        raise
    except Exception as exc:  # SB3 raises many types for damaged archives
        raise PolicyError(
            f"model file {str(path)!r} could not be loaded as {lib.upper()} {name.upper()}: {exc}"
        ) from exc
    stats = None
    if cfg and cfg.normalize:
        from .normalization import FILE_NAME, load_stats

        stats_file = path.parent / FILE_NAME
        if not stats_file.is_file():
            raise PolicyError(f"run {str(path.parent)!r} normalised observations but {FILE_NAME} is missing")
        stats = load_stats(stats_file, int(model.observation_space.shape[0]))
    if check_only and env is None:
        return None
    notes = {}
    if cfg and cfg.physics_version != PHYSICS_VERSION:  # scored on other physics than it learned
        notes["trained_on_physics"] = cfg.physics_version or "before 0.6"
    if env is not None:
        _check_env(path, cfg, model, env)
        if cfg:
            from fault_aircraft_env.baselines.base import env_setup

            diff = env_differences(cfg.env_kwargs, env_setup(env)[0])
            if diff:
                notes["env_differs_from_training"] = diff
    removed = removed_in_use(cfg.hyperparams) if cfg else None
    if removed:
        raise PolicyError(
            f"run {str(path.parent)!r} was trained with {removed}, an option that left the product "
            "(docs/experiments.md names the commit that has it): load it in a checkout of that commit"
        )
    base = None
    scale = 0.0
    spec = cfg.residual_spec if cfg else None
    if spec is not None:
        base = make_policy(spec.base, env)
        scale = float(spec.scale)
    return AgentPolicy(model, stats, base, scale, name=f"{name}:{path}", notes=notes)


def _check_env(path: Path, cfg: RunConfig | None, model, env) -> None:
    from fault_aircraft_env.baselines.base import env_setup

    config, _ = env_setup(env)
    shape = getattr(model.observation_space, "shape", None)
    len_obs = env_obs_len(env)
    allowed = {(len_obs,)}
    if cfg and cfg.residual:  # a residual agent may also see its base's action and state
        from .residual import RESIDUAL_EXTRA

        allowed.add((len_obs + RESIDUAL_EXTRA,))
    if shape not in allowed:
        raise PolicyError(f"model {str(path)!r} expects observations of shape {shape}; this env gives ({len_obs},)")
    if cfg:
        trained = cfg.env_kwargs
        for key in SEMANTIC_ENV_KEYS:
            want = trained.get(key, getattr(type(config)(), key))
            have = getattr(config, key)
            if want != have:
                raise PolicyError(
                    f"model {str(path)!r} was trained with {key} = {want!r}, but the evaluation env "
                    f"has {key} = {have!r}; observations or actions would mean something else "
                    f"(only {', '.join(SEMANTIC_ENV_KEYS)} must agree)"
                )


def env_obs_len(env) -> int:
    space = getattr(env, "single_observation_space", None) or env.observation_space
    return int(space.shape[-1])
