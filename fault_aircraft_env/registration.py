"""Entry points of the task ids: ``FaultAircraftHard-v0``, ``FaultAircraftDamage-v0`` and
``FaultAircraftFrontier-v0`` are ``FaultAircraft-v0`` with the hard, damage and frontier
tasks' conditions (``suites.TASKS``) as their defaults, as Gymnasium registers
BipedalWalkerHardcore beside BipedalWalker. Keywords given to ``gym.make`` go on top, as they
do for ``train.py --task``."""

from __future__ import annotations

import json
from typing import Any

__all__ = [
    "TASK_IDS",
    "damage_env",
    "damage_vector_env",
    "frontier_env",
    "frontier_vector_env",
    "hard_env",
    "hard_vector_env",
]

TASK_IDS = {"hard": "FaultAircraftHard-v0", "damage": "FaultAircraftDamage-v0", "frontier": "FaultAircraftFrontier-v0"}


def _settings(task: str, kwargs: dict[str, Any]) -> dict[str, Any]:
    from .suites import TASKS

    return json.loads(json.dumps(TASKS[task])) | kwargs  # a copy: the task's lists stay the task's


def hard_env(**kwargs: Any):
    from .env import FaultAircraftEnv

    return FaultAircraftEnv(**_settings("hard", kwargs))


def damage_env(**kwargs: Any):
    from .env import FaultAircraftEnv

    return FaultAircraftEnv(**_settings("damage", kwargs))


def hard_vector_env(num_envs: int, **kwargs: Any):
    from .vector_env import FaultAircraftVectorEnv

    return FaultAircraftVectorEnv(num_envs, **_settings("hard", kwargs))


def damage_vector_env(num_envs: int, **kwargs: Any):
    from .vector_env import FaultAircraftVectorEnv

    return FaultAircraftVectorEnv(num_envs, **_settings("damage", kwargs))


def frontier_env(**kwargs: Any):
    from .env import FaultAircraftEnv

    return FaultAircraftEnv(**_settings("frontier", kwargs))


def frontier_vector_env(num_envs: int, **kwargs: Any):
    from .vector_env import FaultAircraftVectorEnv

    return FaultAircraftVectorEnv(num_envs, **_settings("frontier", kwargs))
