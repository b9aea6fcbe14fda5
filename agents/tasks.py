"""The training tasks: the suites' tasks a run draws its episodes from, their env settings as a
run records them, and the validation suite that scores each. A leaf module (the training, the
final selection and the sweeps read it)."""

from __future__ import annotations

import json
from typing import Any

from fault_aircraft_env.suites import MIXED_TASKS, TASKS, VALIDATION_SUITES

__all__ = ["part_env_kwargs", "task_parts", "task_settings", "validation_setup"]


def task_parts(task: str | None) -> tuple[str, ...]:
    """The tasks of ``suites.TASKS`` a training task draws its episodes from: itself, or a
    mixed task's parts (``suites.MIXED_TASKS``), the scored one last."""
    task = task or "default"
    return MIXED_TASKS.get(task, (task,))


def task_settings(task: str | None) -> dict[str, Any]:
    """The env settings of ``task`` (a mixed task's: its scored part's), as a run's config.json
    keeps them: a JSON copy, so the task's tuples read as the recorded lists and stay the task's."""
    return json.loads(json.dumps(TASKS[task_parts(task)[-1]]))


def validation_setup(task: str | None, env_kwargs: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The suite that scores training on ``task`` and the env settings flown over its scenarios.

    Validation flies scenarios drawn as the task's (with their own turbulence, failures and
    starts), so only what the YAML or the command line set on top of the task overrides them.
    A mixed task is scored on its last part, whose settings its runs record."""
    task = task or "default"
    task_json = task_settings(task)
    extra = {k: v for k, v in env_kwargs.items() if k not in task_json or v != task_json[k]}
    return VALIDATION_SUITES[task], extra


def part_env_kwargs(task: str | None, env_kwargs: dict[str, Any]) -> list[dict[str, Any]]:
    """The env settings of each part of ``task`` for a run that records ``env_kwargs``: for a
    plain task those settings; for a mixed one each part's conditions with what the YAML or
    the command line set on top of the scored part (a setting given equal to the scored
    part's own value cannot be told from it in the record, so it stays that part's)."""
    parts = task_parts(task)
    if len(parts) == 1:
        return [dict(env_kwargs)]
    _, extra = validation_setup(task, env_kwargs)
    return [task_settings(p) | extra for p in parts]
