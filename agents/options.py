"""The project's training-only options and their "off" values: what a resume keeps, and what
makes two runs the same run (:func:`run_settings`). A leaf module, read by the training, the
zoo and the sweeps."""

from __future__ import annotations

import dataclasses
from typing import Any

__all__ = ["DEFAULT_RESIDUAL_SCALE", "REMOVED_OPTIONS", "ResidualSpec", "removed_in_use", "run_settings"]

#: a residual agent's correction scale where ``--residual-scale`` is not given
DEFAULT_RESIDUAL_SCALE = 0.1


@dataclasses.dataclass(frozen=True)
class ResidualSpec:
    """A residual agent's base controller and the scale of its correction, checked where it
    is made: a ValueError names the bad one and what is allowed."""

    base: str
    scale: float = DEFAULT_RESIDUAL_SCALE

    def __post_init__(self) -> None:
        from fault_aircraft_env.baselines import RESIDUAL_BASES

        if self.base not in RESIDUAL_BASES:
            raise ValueError(f"--residual {self.base!r}: choose one of {', '.join(RESIDUAL_BASES)}")
        if isinstance(self.scale, bool) or not isinstance(self.scale, int | float) or not 0.0 < self.scale <= 1.0:
            raise ValueError(f"--residual-scale {self.scale!r}: allowed is a number in (0, 1]")

    @classmethod
    def of(cls, base: str | None, scale: float | None) -> ResidualSpec | None:
        """The spec of a run's ``residual`` and ``residual_scale`` (None: the default scale);
        None for a plain agent."""
        if not base:
            return None
        return cls(base, DEFAULT_RESIDUAL_SCALE if scale is None else scale)


# coefficients of the training-only reward terms (agents/shaping.py)
_REWARD_TERMS = ("potential_shaping", "action_rate_penalty", "residual_penalty", "trim_offset_penalty")
# the run's own training-only settings, which a resume keeps, with their "off" values
# (the reward terms: agents/shaping.py; the actor's options: agents/actor.py)
_ACTOR_OPTIONS: dict[str, Any] = {"critic_warmup": 0, "caps": None}
#: options that measured no gain and left the product (docs/experiments.md has what each
#: did and the commit that had it), with their "off" values: a run's config.json may still
#: record them off, and one trained with them on is refused by name
REMOVED_OPTIONS: dict[str, Any] = {
    "correction_loss": 0.0,
    "scenario_replay": 0.0,
    "residual_deadband": 0.0,
    "residual_gate": None,
}
_KEPT_ON_RESUME: dict[str, Any] = dict.fromkeys(_REWARD_TERMS, 0.0) | _ACTOR_OPTIONS | REMOVED_OPTIONS


def removed_in_use(hp: dict[str, Any]) -> str | None:
    """What a run's hyperparameters set of a removed option, as ``"key = value"``; None if none."""
    for key, off in REMOVED_OPTIONS.items():
        if key in hp and hp[key] != off:  # 0 == 0.0: an integer 0 is off too
            return f"{key} = {hp[key]!r}"
    return None


def run_settings(hp: dict[str, Any]) -> dict[str, Any]:
    """A run's recorded hyperparameters as they change the run: a resumed run records its
    training-only terms even where they are off, a fresh one only where given."""
    return {k: v for k, v in hp.items() if not (k in _KEPT_ON_RESUME and v == _KEPT_ON_RESUME[k])}
