"""The project's training-only options and their "off" values: what a resume keeps, and what
makes two runs the same run (:func:`run_settings`). A leaf module, read by the training, the
zoo and the sweeps."""

from __future__ import annotations

from typing import Any

__all__ = ["run_settings"]

# coefficients of the training-only reward terms (agents/shaping.py)
_REWARD_TERMS = ("potential_shaping", "action_rate_penalty", "residual_penalty", "trim_offset_penalty")
# the run's own training-only settings, which a resume keeps, with their "off" values
# (the reward terms: agents/shaping.py; the actor's options: agents/actor.py; which
# episodes are drawn: agents/replay.py)
_ACTOR_OPTIONS: dict[str, Any] = {"critic_warmup": 0, "caps": None, "correction_loss": 0.0}
_SAMPLING_OPTIONS: dict[str, Any] = {"scenario_replay": 0.0}
# how a residual agent's output becomes its correction (agents/residual.py); the evaluated
# agent reads it from the run's config.json, so a resume cannot change it either
_RESIDUAL_OPTIONS: dict[str, Any] = {"residual_deadband": 0.0, "residual_gate": None}
_KEPT_ON_RESUME: dict[str, Any] = (
    dict.fromkeys(_REWARD_TERMS, 0.0) | _ACTOR_OPTIONS | _SAMPLING_OPTIONS | _RESIDUAL_OPTIONS
)


def run_settings(hp: dict[str, Any]) -> dict[str, Any]:
    """A run's recorded hyperparameters as they change the run: a resumed run records its
    training-only terms even where they are off, a fresh one only where given."""
    return {k: v for k, v in hp.items() if not (k in _KEPT_ON_RESUME and v == _KEPT_ON_RESUME[k])}
