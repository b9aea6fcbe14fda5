"""A training run's record, ``config.json``: the one reader and writer of that file.

``train.py`` writes it into every model folder it saves (the run, ``best/``,
``checkpoints/step_N/``); loading, resuming, the sweep's bookkeeping, the zoo, the
leaderboard and the scripts read it through :meth:`RunConfig.read`, which checks it as it
reads. What the run was asked for comes first, then where it ran, then its outcome (filled
in by the saves: ``timesteps_done`` at each, ``interrupted`` and the wall times at the end).

Schema versions:

- 0 (packages 0.1-0.4, no ``schema`` key): ``eval_freq`` and ``eval_scenarios`` were not
  recorded; they are read from the stored command line (or its defaults).
- 1: ``schema``, ``eval_freq`` and ``eval_scenarios`` recorded.
- 2: ``select_last`` recorded (``train.py --select-last``: how many of the last validated
  models competed for ``best/`` on the whole validation suite; 0, as before, for none), and
  in a ``best/`` so chosen ``selection``: the suite, its version, the candidates and the
  run's own steps, with the run's wall times beside it (the cost of the model is the run's).
"""

from __future__ import annotations

import dataclasses
import json
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fault_aircraft_env import ENV_ID
from fault_aircraft_env.atomic import atomic_write_json
from fault_aircraft_env.baselines import RESIDUAL_BASES
from fault_aircraft_env.checks import is_real, short_repr

from .errors import ConfigError
from .options import ResidualSpec

__all__ = ["EVAL_DEFAULTS", "FILE_NAME", "SCHEMA", "RunConfig"]

FILE_NAME = "config.json"
SCHEMA = 3  # 3: env_overrides recorded apart from the task's settings

# train.py's validation defaults (agents/train_cli.py), also for what schema 0 did not record
# more batched envs than any recipe uses by two orders, and still within this machine's memory:
# a config.json (or --n-envs) beyond it is a typo or an attack, not a run
MAX_N_ENVS = 4096
EVAL_DEFAULTS = {"eval_freq": 50_000, "eval_scenarios": 10}
# keys written only when they hold something: the SBX versions, and the outcome before the saves fill it
_OMITTED_IF_NONE = (
    "env_overrides",
    "physics_version",
    "sbx_version",
    "jax_version",
    "timesteps_done",
    "interrupted",
    "train_wall_s",
    "train_wall_total_s",
    "selection",
)


@dataclass(frozen=True)
class RunConfig:
    """What a run was trained with, on what, and how it ended (see the module docstring)."""

    algo: str
    # the rest default to what a hand-written config (the algorithm alone, beside a model) means
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    # what the YAML and --env-kwargs set on top of the task's settings (env_kwargs holds the
    # merge, as flown); None in runs made before it was recorded
    env_overrides: dict[str, Any] | None = None
    n_envs: int = 1
    seed: int = 0
    total_timesteps: int | None = None
    hyperparams: dict[str, Any] = field(default_factory=dict)
    env_id: str = ENV_ID
    policy: str = "MlpPolicy"
    normalize: bool = False
    residual: str | None = None
    residual_scale: float | None = None
    task: str = "default"
    validation_suite: str | None = None
    eval_freq: int = EVAL_DEFAULTS["eval_freq"]
    eval_scenarios: int = EVAL_DEFAULTS["eval_scenarios"]
    select_last: int = 0
    command: str = ""
    package_version: str | None = None
    # the physics the run was trained on (fault_aircraft_env.physics); None: before it was recorded
    physics_version: str | None = None
    commit: str | None = None
    lib: str = "sb3"
    sb3_version: str | None = None
    sbx_version: str | None = None
    jax_version: str | None = None
    torch_version: str | None = None
    python: str | None = None
    # the result can depend on them (floating-point sums split over threads): recorded, to rerun alike
    threads: dict[str, int] | None = None
    resumed_from: str | None = None
    warnings: list[str] = field(default_factory=list)
    timesteps_done: int | None = None
    interrupted: bool | None = None
    train_wall_s: float | None = None
    train_wall_total_s: float | None = None
    # best/ after the final selection (agents/selection.py): how it was chosen, and from how long a run
    selection: dict[str, Any] | None = None
    schema: int = SCHEMA

    @property
    def finished(self) -> bool:
        """The run's own final save, not stopped by a signal (a checkpoint or ``best/`` is not)."""
        return self.timesteps_done is not None and self.interrupted is False

    @property
    def run_timesteps(self) -> int | None:
        """The steps of the run the model came from: a ``best/`` of the final selection was
        chosen at fewer steps than its run trained, and costs the run's."""
        return (self.selection or {}).get("run_timesteps") or self.timesteps_done

    @property
    def residual_spec(self) -> ResidualSpec | None:
        """The residual base and scale (the default scale where a run did not record one)."""
        return ResidualSpec.of(self.residual, self.residual_scale)

    def identity(self) -> dict[str, Any]:
        """What makes two runs the same configuration, seeds and lengths aside, in JSON form:
        the algorithm and library, the hyperparameters as they change the run
        (:func:`options.run_settings`: a resumed seed is the same configuration), the env
        settings, the residual base and scale, the task. The zoo (its hyperparameter hash) and
        the sweeps (is this run done?) both ask it."""
        from .options import run_settings

        spec = self.residual_spec
        doc = {
            "algo": self.algo,
            "lib": self.lib,
            "hyperparams": run_settings(self.hyperparams),
            "env_kwargs": self.env_kwargs,
            "residual": spec.base if spec else None,
            "residual_scale": spec.scale if spec else None,
            "task": self.task,
        }
        return json.loads(json.dumps(doc, default=str))

    def replace(self, **changes: Any) -> RunConfig:
        return dataclasses.replace(self, **changes)

    def to_json(self) -> dict[str, Any]:
        doc = dataclasses.asdict(self)
        return {k: v for k, v in doc.items() if not (v is None and k in _OMITTED_IF_NONE)}

    def write(self, folder: Path) -> None:
        atomic_write_json(Path(folder) / FILE_NAME, self.to_json())

    @classmethod
    def from_json(cls, doc: Any, where: str = FILE_NAME) -> RunConfig:
        """A RunConfig from a parsed config.json, checked; a ConfigError names the bad key."""
        if not isinstance(doc, dict):
            raise ConfigError(f"run config {where!r} must be a JSON object, got {type(doc).__name__}")
        from .algos import ALGOS, LIBS

        schema = doc.get("schema", 0)
        if isinstance(schema, bool) or not isinstance(schema, int) or not 0 <= schema <= SCHEMA:
            raise ConfigError(
                f"run config {where!r}: schema = {schema!r}; this package reads schemas 0-{SCHEMA} "
                "(a newer package wrote it?)"
            )
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(doc) - names)
        if unknown:
            raise ConfigError(f"run config {where!r}: unknown key(s) {unknown}; allowed: {', '.join(sorted(names))}")
        if "algo" not in doc:
            raise ConfigError(f"run config {where!r}: no algo; allowed: {', '.join(ALGOS)}")
        doc = dict(doc)
        if schema == 0:
            doc |= _eval_settings_from_command(doc.get("command") or "")
            doc["schema"] = SCHEMA
        if doc.get("task") is None:
            doc["task"] = "default"
        if doc.get("lib") is None:
            doc["lib"] = "sb3"
        if doc["algo"] not in ALGOS:
            raise ConfigError(f"run config {where!r}: algo = {doc['algo']!r}; allowed: {', '.join(ALGOS)}")
        if doc["lib"] not in LIBS:
            raise ConfigError(f"run config {where!r}: lib = {doc['lib']!r}; allowed: {', '.join(LIBS)}")
        for key in ("env_kwargs", "hyperparams"):
            if not isinstance(doc.get(key, {}), dict):
                raise ConfigError(f"run config {where!r}: {key} = {doc[key]!r} must be a JSON object")
        if not isinstance(doc.get("env_overrides") or {}, dict):
            raise ConfigError(f"run config {where!r}: env_overrides = {doc['env_overrides']!r} must be a JSON object")
        if not isinstance(doc.get("selection") or {}, dict):
            raise ConfigError(f"run config {where!r}: selection = {doc['selection']!r} must be a JSON object or null")
        for key, low in (
            ("n_envs", 1),
            ("total_timesteps", 1),
            ("eval_freq", 1),
            ("eval_scenarios", 1),
            ("select_last", 0),
            ("seed", 0),
        ):
            v = doc.get(key, low)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ConfigError(f"run config {where!r}: {key} = {short_repr(v)} must be an integer >= {low}")
        if doc.get("n_envs", 1) > MAX_N_ENVS:
            n_envs = short_repr(doc["n_envs"])
            raise ConfigError(f"run config {where!r}: n_envs = {n_envs}: allowed is at most {MAX_N_ENVS}")
        from fault_aircraft_env.suites import TRAINING_TASKS

        if not isinstance(doc["task"], str) or doc["task"] not in TRAINING_TASKS:
            raise ConfigError(
                f"run config {where!r}: task = {short_repr(doc['task'])}; allowed: {', '.join(TRAINING_TASKS)}"
            )
        if doc.get("residual") not in (None, *RESIDUAL_BASES):
            raise ConfigError(
                f"run config {where!r}: residual = {doc['residual']!r}; allowed: null, {', '.join(RESIDUAL_BASES)}"
            )
        if doc.get("normalize") not in (None, True, False):
            raise ConfigError(f"run config {where!r}: normalize = {doc['normalize']!r} must be true or false")
        scale = doc.get("residual_scale")
        if doc.get("residual") and not (is_real(scale) and 0 < scale <= 1):
            raise ConfigError(f"run config {where!r}: residual_scale = {scale!r} must be a number in (0, 1]")
        try:
            from fault_aircraft_env.task import TaskConfig

            TaskConfig.from_kwargs(doc.get("env_kwargs", {}))
        except ValueError as exc:
            raise ConfigError(f"run config {where!r}: env_kwargs: {exc}") from exc
        doc["normalize"] = bool(doc.get("normalize"))
        return cls(**doc)

    @classmethod
    def read(cls, path: str | Path) -> RunConfig | None:
        """The config of a model folder, or of the folder of a model file (``RUN`` or
        ``RUN/model.zip``), checked; None if it has none."""
        path = Path(path)
        file = path / FILE_NAME if path.is_dir() else path.parent / FILE_NAME
        if not file.is_file():
            return None
        try:
            doc = json.loads(file.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
            raise ConfigError(f"run config {str(file)!r} is not valid JSON: {exc}") from exc
        return cls.from_json(doc, str(file))


def _eval_settings_from_command(command: str) -> dict[str, int]:
    """Schema 0 recorded the validation settings only in the command line."""
    try:
        words = shlex.split(command)
    except ValueError:
        words = []
    out = dict(EVAL_DEFAULTS)
    for key in out:
        flag = "--" + key.replace("_", "-")
        if flag in words[:-1]:
            try:
                out[key] = int(words[words.index(flag) + 1])
            except ValueError:
                pass
    return out
