"""Resolve a policy spec (a classical baseline's name or a trained SB3 model's path) for an env.

Module-level and picklable, so process-parallel evaluation can use it. SB3 and torch
are imported only when a model path is given.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fault_aircraft_env.baselines import POLICIES, PolicyError
from fault_aircraft_env.baselines import make_policy as make_classical

__all__ = ["check_policy_spec", "policy_for_spec"]


def check_policy_spec(spec: str, algo: str | None = None, trust_model: bool = False) -> None:
    """Fail early with a clear message: unknown name, missing or corrupt model file."""
    if spec in POLICIES:
        return
    if spec.startswith("zoo:"):  # a shipped agent by name (agents/zoo)
        from .loading import load_agent

        load_agent(spec, algo=algo, check_only=True, trust_model=trust_model)
        return
    path = Path(spec)
    if spec.endswith(".zip") or path.suffix or "/" in spec:
        from .loading import load_agent

        load_agent(path, algo=algo, check_only=True, trust_model=trust_model)
        return
    raise PolicyError(
        f"unknown policy {spec!r}; available: {', '.join(sorted(POLICIES))}, zoo:NAME (a shipped agent), "
        "or a path to a trained SB3 model .zip"
    )


def policy_for_spec(spec: str, env: Any, algo: str | None = None, trust_model: bool = False) -> Any:
    """A ``predict``-protocol policy for ``env`` (``trust_model``: see :func:`agents.loading.load_agent`)."""
    if spec in POLICIES:
        return make_classical(spec, env)
    check_policy_spec(spec, algo, trust_model)
    from .loading import load_agent

    return load_agent(spec if spec.startswith("zoo:") else Path(spec), algo=algo, env=env, trust_model=trust_model)
