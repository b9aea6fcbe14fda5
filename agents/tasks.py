"""The training tasks: the suites' tasks a run draws its episodes from, their env settings as a
run records them, and the validation suite that scores each. A leaf module (the training, the
final selection and the sweeps read it)."""

from __future__ import annotations

import json
from typing import Any

from fault_aircraft_env.suites import TASKS, VALIDATION_SUITES

__all__ = ["task_settings", "validation_setup"]


def task_settings(task: str | None) -> dict[str, Any]:
    """The env settings of ``task``, as a run's config.json keeps them: a JSON copy, so the
    task's tuples read as the recorded lists and stay the task's."""
    return json.loads(json.dumps(TASKS[task or "default"]))


def validation_setup(
    task: str | None, env_kwargs: dict[str, Any], overrides: dict[str, Any] | None = None
) -> tuple[str, dict[str, Any]]:
    """The suite that scores training on ``task`` and the env settings flown over its scenarios.

    Validation flies scenarios drawn as the task's (with their own turbulence, failures and
    starts), so only what the YAML or the command line set on top of the task overrides them:
    ``overrides`` as a run recorded them, or for a run made before they were recorded, what of
    ``env_kwargs`` differs from the task's own settings."""
    task = task or "default"
    if overrides is not None:
        return VALIDATION_SUITES[task], dict(overrides)
    task_json = task_settings(task)
    extra = {k: v for k, v in env_kwargs.items() if k not in task_json or v != task_json[k]}
    return VALIDATION_SUITES[task], extra
