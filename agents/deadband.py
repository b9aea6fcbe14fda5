"""The residual agent's deadband (``residual_deadband``), without torch: ``train.py`` checks the
setting before it imports the learning stack, and the residual wrapper applies it
(``agents/residual.py`` has why a deadband)."""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_aircraft_env.checks import is_real

__all__ = ["DEADBAND_ALLOWED", "check_deadband", "deadband", "is_deadband"]

DEADBAND_ALLOWED = "a number in [0, 1) (0: off)"


def is_deadband(d: Any) -> bool:
    """Whether ``d`` is an allowed deadband: a real number in [0, 1), not a bool."""
    return is_real(d) and 0.0 <= d < 1.0


def check_deadband(d: Any) -> float:
    """``d`` as a float, or a ValueError naming it and what is allowed."""
    if not is_deadband(d):
        raise ValueError(f"residual_deadband = {d!r}: allowed is {DEADBAND_ALLOWED}")
    return float(d)


def deadband(a: np.ndarray, d: float) -> np.ndarray:
    """The agent's output soft-thresholded at ``d`` and rescaled onto [-1, 1]: exactly 0 where
    ``|a| <= d``, ``a`` itself at ``d = 0`` and at the ends of the range."""
    a = np.clip(np.asarray(a, dtype=np.float32), -1.0, 1.0)
    if d == 0.0:
        return a
    return (np.sign(a) * np.maximum(np.abs(a) - d, 0.0) / (1.0 - d)).astype(np.float32)
