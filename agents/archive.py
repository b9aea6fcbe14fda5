"""Read and write SB3 and SBX ``model.zip`` archives without unpickling anything.

An SB3 archive holds a JSON ``data`` entry, some of whose values are cloudpickled objects
(spaces, schedules, buffers' classes, the last observation, and for SBX the whole policy with
its weights), and the weights as ``.pth`` files. Unpickling runs whatever code the file's
author put there, and a model that then flies normally shows nothing. So the loader here
never unpickles:

- every pickled entry is replaced before SB3 reads it (SB3's ``custom_objects``), by a value
  rebuilt from the entry's own JSON description, the run's ``config.json`` and the
  algorithm's defaults (:data:`_REBUILT`); an entry it does not know is refused;
- the ``.pth`` weights are read by SB3 with ``torch.load(weights_only=True)``;
- SBX keeps its weights in the pickled policy, so :func:`save_model` writes them a second
  time as flax msgpack (:data:`SBX_STATES`, arrays only), which the loader restores into a
  freshly built policy. The pickled copy stays, so that ``sbx.SAC.load`` still reads the file,
  unless :func:`compact` dropped it (the zoo's files: then only this loader reads them).

``trust=True`` (``--trust-model``) loads an archive the old way, with a warning: for a file of
your own that predates the safe form (an SBX model saved before it), to be saved again.
"""

from __future__ import annotations

import inspect
import io
import json
import re
import warnings
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from fault_aircraft_env.baselines import PolicyError

from .errors import ConfigError

__all__ = ["SBX_STATES", "UnsafeModelError", "compact", "load_model", "save_model", "schedule"]

SBX_STATES = "sbx_states.msgpack"  # SBX's train states and random keys, flax msgpack (arrays only)
_MAX_DATA_BYTES = 64 * 2**20  # the JSON entry; an SBX model's holds its whole policy unless compacted
# buffers the algorithms build by themselves when the entry is None (their _setup_model)
_STANDARD_BUFFERS = {"ReplayBuffer", "NStepReplayBuffer", "RolloutBuffer"}
_PICKLED_NONE = "gAROLg=="  # base64 of pickle.dumps(None): what compact() leaves of a module
_INIT_NAME = re.compile(r"<function (\w+)\.__init__ at ")


class UnsafeModelError(ConfigError):
    """A model archive that cannot be read without unpickling (load it with ``trust=True``
    only if you trust its author)."""


def schedule(value: Any) -> Any:
    """rl-zoo's ``lin_X``: linear decay from X to 0 over training; anything else as it is."""
    if isinstance(value, str) and value.startswith("lin_"):
        start = float(value[4:])
        return lambda progress: progress * start
    return value


def save_model(model: Any, fh: BinaryIO) -> None:
    """``model.save`` into ``fh``, and for an SBX model its train states as :data:`SBX_STATES`
    beside SBX's own pickled copy, so that :func:`load_model` can read it safely."""
    buf = io.BytesIO()
    model.save(buf)
    states = _sbx_states(model)
    if states:
        from flax import serialization

        with zipfile.ZipFile(buf, "a", compression=zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(SBX_STATES, serialization.to_bytes(states))
    fh.write(buf.getvalue())


def load_model(
    cls: type,
    path: str | Path,
    *,
    hyperparams: Mapping[str, Any] | None = None,
    seed: int | None = None,
    trust: bool = False,
    **kwargs: Any,
) -> Any:
    """``cls.load(path, **kwargs)`` without unpickling any entry of the archive (see the module
    docstring). ``hyperparams``: the run's (``config.json``), for what training resumes with
    (learning rate, clip range, train frequency); ``None``: the algorithm's defaults, which
    only a resumed run would notice. ``trust``: load the old way, with a warning.

    Raises
    ------
    UnsafeModelError
        The archive holds a pickled entry this loader cannot rebuild, or is an SBX model
        without :data:`SBX_STATES`.
    """
    path = Path(path)
    if trust:
        warnings.warn(
            f"loading {str(path)!r} with --trust-model: its pickled entries are unpickled, which runs any code "
            "they hold",
            stacklevel=2,
        )
        return _load(cls, path, **kwargs)
    data, names = _read_data(path)
    sbx = _is_sbx(cls)
    if sbx and SBX_STATES not in names:
        raise UnsafeModelError(
            f"model file {str(path)!r} is an SBX model without its weights in safe form ({SBX_STATES}); "
            "if you trust it, load it once with --trust-model and save it again"
        )
    ctx = _Context(cls, dict(hyperparams or {}), seed, str(path))
    custom: dict[str, Any] = {}
    for key, entry in data.items():
        if not (isinstance(entry, dict) and ":serialized:" in entry):
            continue
        rebuild = _REBUILT.get(key)
        if rebuild is None and sbx and key in _SBX_REBUILT_BY_SETUP:
            rebuild = _none
        if rebuild is None:
            raise UnsafeModelError(
                f"model file {str(path)!r} holds a pickled entry {key!r} ({entry.get(':type:', '?')}) that "
                "cannot be rebuilt without running its code; load it with --trust-model only if you trust "
                "its author"
            )
        custom[key] = rebuild(entry, ctx)
    if "target_entropy" in custom and "action_space" in custom:  # SBX's 'auto' needs the env's action space
        custom["target_entropy"] = _target_entropy(ctx.hp, custom["action_space"])
    model = _load(cls, path, custom_objects=custom, **kwargs)
    if sbx:
        _restore_sbx_states(model, path)
    return model


def _load(cls: type, path: Path, **kwargs: Any) -> Any:
    """SB3's load, without its warning that a saved n-step run's ``n_steps`` "is ignored": the
    archive restores the n-step buffer and its settings itself (tested)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"`n_steps=\d+` is ignored because a custom `replay_buffer_class`")
        return cls.load(path, **kwargs)


def _read_data(path: Path) -> tuple[dict[str, Any], set[str]]:
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if "data" not in names:
                raise ConfigError(f"model file {str(path)!r} has no 'data' entry: not an SB3 model")
            if archive.getinfo("data").file_size > _MAX_DATA_BYTES:
                raise ConfigError(f"model file {str(path)!r}: its 'data' entry is over {_MAX_DATA_BYTES} bytes")
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, OSError, ValueError, RecursionError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"model file {str(path)!r} could not be read as an SB3 model: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"model file {str(path)!r}: its 'data' entry is not a JSON object")
    return data, names


class _Context:
    """What a rebuilt entry may use: the class, the run's hyperparameters and seed, and the
    file's name for errors."""

    def __init__(self, cls: type, hp: dict[str, Any], seed: int | None, path: str):
        self.cls, self.hp, self.seed, self.path = cls, hp, seed, path

    def default(self, name: str) -> Any:
        """The algorithm's own default of a constructor argument."""
        param = inspect.signature(self.cls.__init__).parameters.get(name)
        return None if param is None or param.default is inspect.Parameter.empty else param.default

    def refuse(self, key: str, why: str) -> UnsafeModelError:
        return UnsafeModelError(
            f"model file {self.path!r}: its pickled {key!r} {why}; load it with --trust-model only if you trust "
            "its author"
        )


def _none(entry: dict[str, Any], ctx: _Context) -> None:
    """An entry the algorithm builds again when it is None (the last observation, the episode
    buffers, SBX's modules: its ``_setup_model``)."""
    return None


def _box(key: str) -> Callable[[dict[str, Any], _Context], Any]:
    def rebuild(entry: dict[str, Any], ctx: _Context) -> Any:
        from gymnasium import spaces

        if entry.get(":type:") != "<class 'gymnasium.spaces.box.Box'>":
            raise ctx.refuse(key, f"is a {entry.get(':type:')}, and only a gymnasium Box is rebuilt")
        try:
            shape = tuple(int(n) for n in json.loads(str(entry["_shape"])))
            dtype = np.dtype(str(entry["dtype"]))
            if dtype not in (np.float32, np.float64):
                raise ValueError(f"dtype {dtype}")
            low, high = (_numbers(str(entry[b]), shape) for b in ("low", "high"))
            return spaces.Box(low.reshape(shape).astype(dtype), high.reshape(shape).astype(dtype), shape, dtype)
        except (KeyError, ValueError, TypeError) as exc:
            raise ctx.refuse(key, f"has no readable description ({exc})") from None

    return rebuild


def _numbers(text: str, shape: tuple[int, ...]) -> np.ndarray:
    """The bounds of a Box as numpy printed them (``[-10. -10. ...]``), checked against its shape."""
    if "..." in text:
        raise ValueError("its bounds were printed shortened")
    values = np.array(text.replace("[", " ").replace("]", " ").split(), dtype=np.float64)
    if values.size != int(np.prod(shape)):
        raise ValueError(f"{values.size} bounds for shape {shape}")
    return values


def _policy_class(entry: dict[str, Any], ctx: _Context) -> Any:
    """The algorithm's MlpPolicy, the only policy the project trains: the entry's module must be
    that class's."""
    cls = ctx.cls.policy_aliases["MlpPolicy"]  # type: ignore[attr-defined]
    if entry.get("__module__") != cls.__module__ or _class_name(entry) not in (None, cls.__name__):
        raise ctx.refuse("policy_class", f"is not {cls.__module__}.{cls.__name__} (MlpPolicy)")
    return cls


def _class_name(entry: dict[str, Any]) -> str | None:
    match = _INIT_NAME.match(str(entry.get("__init__", "")))
    return match.group(1) if match else None


def _buffer_class(key: str) -> Callable[[dict[str, Any], _Context], Any]:
    def rebuild(entry: dict[str, Any], ctx: _Context) -> None:
        name = _class_name(entry)
        if entry.get("__module__") != "stable_baselines3.common.buffers" or name not in _STANDARD_BUFFERS:
            raise ctx.refuse(key, f"is {entry.get('__module__')}.{name}, not one of SB3's own buffers")
        return None  # the algorithm picks the same one again from n_steps (its _setup_model)

    return rebuild


def _hyperparam(name: str) -> Callable[[dict[str, Any], _Context], Any]:
    """A training setting from the run's hyperparameters, else the algorithm's default."""

    def rebuild(entry: dict[str, Any], ctx: _Context) -> Any:
        return schedule(ctx.hp[name]) if name in ctx.hp else ctx.default(name)

    return rebuild


def _policy_kwargs(entry: dict[str, Any], ctx: _Context) -> dict[str, Any]:
    """The run's policy_kwargs with what the algorithm adds to them itself (A2C's RMSprop, a
    class, is what makes SB3 pickle them): its constructor, asked without building anything."""
    if not ctx.hp:
        raise ctx.refuse("policy_kwargs", "holds classes, which only the run's config.json can name")
    kwargs = dict(ctx.hp.get("policy_kwargs") or {})
    own = {k: ctx.hp[k] for k in ("use_rms_prop", "rms_prop_eps") if k in ctx.hp}
    policy = ctx.cls.policy_aliases["MlpPolicy"]  # type: ignore[attr-defined]
    return ctx.cls(policy, env=None, policy_kwargs=kwargs, _init_setup_model=False, **own).policy_kwargs


def _key(entry: dict[str, Any], ctx: _Context) -> Any:
    import jax

    return jax.random.PRNGKey(0 if ctx.seed is None else int(ctx.seed))  # replaced by SBX_STATES' own


def _target_entropy(hp: Mapping[str, Any], action_space: Any) -> float:
    value = hp.get("target_entropy", "auto")
    return -float(np.prod(action_space.shape)) if value == "auto" else float(value)


_REBUILT: dict[str, Callable[[dict[str, Any], _Context], Any]] = {
    "policy_class": _policy_class,
    "policy_kwargs": _policy_kwargs,
    "observation_space": _box("observation_space"),
    "action_space": _box("action_space"),
    "learning_rate": _hyperparam("learning_rate"),
    "clip_range": _hyperparam("clip_range"),
    "train_freq": _hyperparam("train_freq"),
    "lr_schedule": _none,  # made again from learning_rate
    "_last_obs": _none,  # training starts from a reset, as SB3 does when it is given an env
    "_last_episode_starts": _none,
    "_last_original_obs": _none,
    "ep_info_buffer": _none,
    "ep_success_buffer": _none,
    "action_noise": _none,  # TD3's and DDPG's: train.py passes its own on resume
    "replay_buffer_class": _buffer_class("replay_buffer_class"),
    "rollout_buffer_class": _buffer_class("rollout_buffer_class"),
    "target_entropy": _none,  # set from the action space once it is rebuilt
    "key": _key,
}
# SBX's modules and train states: built afresh by its _setup_model, the states then read from SBX_STATES
_SBX_REBUILT_BY_SETUP = {
    *("policy", "actor", "qf", "vf", "ent_coef", "ent_coef_state"),
    *("clip_range_schedule", "adaptive_lr"),  # SBX's PPO
}


def _is_sbx(cls: type) -> bool:
    """An SBX algorithm, or the project's subclass of one (agents/actor.py)."""
    return any(c.__module__.startswith("sbx.") for c in cls.__mro__)


def _sbx_states(model: Any) -> dict[str, Any]:
    """SBX's train states and random keys, by attribute path (``policy.actor_state``, ``key``)."""
    if not _is_sbx(type(model)):
        return {}
    import jax
    from flax.training.train_state import TrainState

    out: dict[str, Any] = {}
    for prefix, owner in (("", model), ("policy.", getattr(model, "policy", None))):
        for name, value in sorted(vars(owner or object()).items()):
            if isinstance(value, TrainState) or (isinstance(value, jax.Array) and name.endswith("key")):
                out[prefix + name] = value
    return out


def _restore_sbx_states(model: Any, path: Path) -> None:
    from flax import serialization

    with zipfile.ZipFile(path) as archive:
        raw = archive.read(SBX_STATES)
    target = _sbx_states(model)
    try:
        saved = serialization.msgpack_restore(raw)
        if not isinstance(saved, dict) or set(saved) != set(target):
            raise ValueError(f"it holds {sorted(saved) if isinstance(saved, dict) else type(saved).__name__}")
        restored = serialization.from_state_dict(target, saved)
    except (ValueError, TypeError, KeyError) as exc:
        raise ConfigError(f"model file {str(path)!r}: {SBX_STATES} does not fit its policy: {exc}") from None
    for dotted, value in restored.items():
        owner = model.policy if dotted.startswith("policy.") else model
        setattr(owner, dotted.removeprefix("policy."), value)


def compact(path: str | Path) -> int:
    """Rewrite an SBX model archive with its pickled modules (the policy and its parts, which
    :func:`load_model` builds afresh and fills from :data:`SBX_STATES`) pickled as None; every
    other entry stays. For files that ship (the zoo's): the pickled policy holds the weights a
    second time, beside :data:`SBX_STATES`. Afterwards only
    :func:`load_model` without ``trust`` loads the file whole. Returns the bytes saved."""
    from fault_aircraft_env.atomic import atomic_open

    path = Path(path)
    data, _ = _read_data(path)
    for key, entry in data.items():
        if isinstance(entry, dict) and ":serialized:" in entry and key in _SBX_REBUILT_BY_SETUP:
            entry[":serialized:"] = _PICKLED_NONE
    before = path.stat().st_size
    with zipfile.ZipFile(path) as src, atomic_open(path, "wb") as fh:
        with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED) as dst:
            for info in src.infolist():
                dst.writestr(info, json.dumps(data, indent=4) if info.filename == "data" else src.read(info))
    return before - path.stat().st_size


def upgrade(path: str | Path, cls: type) -> bool:
    """Rewrite an SBX archive of your own with :data:`SBX_STATES`, loading it once the old way
    (which unpickles it: only for files you trust). False if it had them already."""
    from fault_aircraft_env.atomic import atomic_open

    path = Path(path)
    _, names = _read_data(path)
    if SBX_STATES in names or not _is_sbx(cls):
        return False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = load_model(cls, path, trust=True, device="cpu")
    with atomic_open(path, "wb") as fh:
        save_model(model, fh)
    return True


def main(argv: list[str] | None = None) -> int:
    """``python -m fault_aircraft_env.agents.archive --trust-model RUN/model.zip ...``: give SBX
    models saved before the safe form their :data:`SBX_STATES` (each is unpickled once, so only
    files you trust). ``--compact``: drop the pickled blobs the safe loader never reads
    (:func:`compact`), checking that the loaded policy acts as before, to the bit."""
    import argparse

    from .algos import algo_class
    from .run_config import RunConfig

    ap = argparse.ArgumentParser(prog="python -m fault_aircraft_env.agents.archive", description=main.__doc__)
    ap.add_argument("models", nargs="+", type=Path, help="model.zip files of train.py runs (config.json beside)")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--trust-model", action="store_true", help="you trust these files' authors: upgrade them")
    mode.add_argument("--compact", action="store_true", help="drop the pickled copies the safe loader rebuilds")
    args = ap.parse_args(argv)
    for p in args.models:
        try:
            cfg = RunConfig.read(p.parent)
            if cfg is None:
                raise ConfigError(f"{str(p)!r}: no config.json beside it")
            cls = algo_class(cfg.algo, cfg.lib)
            if args.compact:
                print(f"{p}: {_compact_checked(p, cls, cfg)} bytes smaller, its actions unchanged")
                continue
            done = upgrade(p, cls)
        except PolicyError as exc:
            ap.error(str(exc))
        print(f"{p}: {'rewritten with ' + SBX_STATES if done else 'nothing to do'}")
    return 0


def _compact_checked(path: Path, cls: type, cfg: Any) -> int:
    """:func:`compact`, with the policy's deterministic actions on random observations equal
    before and after (else the file is put back and the run stops)."""
    original = path.read_bytes()

    def actions() -> np.ndarray:
        model = load_model(cls, path, hyperparams=cfg.hyperparams, seed=cfg.seed, device="cpu")
        obs = np.random.default_rng(0).uniform(-1, 1, (16, *model.observation_space.shape))
        return model.predict(obs.astype(model.observation_space.dtype), deterministic=True)[0]

    before = actions()
    saved = compact(path)
    if not np.array_equal(before, actions()):
        path.write_bytes(original)
        raise ConfigError(f"{str(path)!r}: compacted, it acted otherwise; left as it was")
    return saved


if __name__ == "__main__":
    raise SystemExit(main())
