"""fault-aircraft-env: a Gymnasium benchmark for fault-tolerant flight control.

Importing this package registers ``FaultAircraft-v0``, and ``FaultAircraftHard-v0`` and
``FaultAircraftDamage-v0`` (the same env with the hard and damage tasks as defaults)::

    import gymnasium as gym
    import fault_aircraft_env  # noqa: F401  (or gym.make("fault_aircraft_env:FaultAircraft-v0"))

    env = gym.make("FaultAircraft-v0")
    envs = gym.make_vec("FaultAircraft-v0", num_envs=64)  # natively batched
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from gymnasium.envs.registration import register, registry

try:
    __version__ = version("fault-aircraft-env")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0+unknown"

from .timing import MAX_EPISODE_STEPS  # 60 s at 20 Hz, TaskConfig's default episode

ENV_ID = "FaultAircraft-v0"

if ENV_ID not in registry:
    # no registered time limit: the env truncates itself at episode_s, and reports its episode's
    # length in env.spec.max_episode_steps (a registered 1200 steps cut a 90 s episode at 60 s)
    register(
        id=ENV_ID,
        entry_point="fault_aircraft_env.env:FaultAircraftEnv",
        vector_entry_point="fault_aircraft_env.vector_env:FaultAircraftVectorEnv",
        max_episode_steps=None,
    )
from .registration import TASK_IDS  # noqa: E402 (light: the factories import the env when called)

for _task, _id in TASK_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point=f"fault_aircraft_env.registration:{_task}_env",
            vector_entry_point=f"fault_aircraft_env.registration:{_task}_vector_env",
            max_episode_steps=None,
        )
del _task, _id

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS", "__version__", "make", "make_vec"]


def _time_limit(kwargs: dict) -> int:
    """``max_episode_steps`` if given (taken out of ``kwargs``), else the episode's length from
    the env settings in ``kwargs`` (checked, naming a bad one; the render and autoreset modes
    are not settings)."""
    from .task import TaskConfig

    given = kwargs.pop("max_episode_steps", None)
    settings = {k: v for k, v in kwargs.items() if k not in ("render_mode", "autoreset_mode", "info_mode")}
    steps = TaskConfig.from_kwargs(settings).episode_steps
    return steps if given is None else given


def make(**kwargs):
    """``gymnasium.make("FaultAircraft-v0", **kwargs)`` with a ``TimeLimit`` wrapper matching
    ``episode_s`` and ``control_hz``, for clients that look for one."""
    import gymnasium as gym

    steps = _time_limit(kwargs)
    return gym.make(ENV_ID, max_episode_steps=steps, **kwargs)


def make_vec(num_envs: int, **kwargs):
    """``gymnasium.make_vec("FaultAircraft-v0", num_envs, **kwargs)`` with the matching time
    limit; ``autoreset_mode`` and ``max_episode_steps`` go to the vector env as they are."""
    import gymnasium as gym

    steps = _time_limit(kwargs)
    return gym.make_vec(ENV_ID, num_envs=num_envs, max_episode_steps=steps, **kwargs)
