"""The checks every entry point shares: what counts as a real number, a count and a seed.

One definition, so that the task's settings, the failure specs, ``make_vec`` and the batched
``reset`` refuse the same things with the same words: the setting's name, the value, and what
is allowed. Nothing here knows about aircraft.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "SettingError",
    "UnknownSettingError",
    "check_count",
    "check_seeds",
    "is_finite",
    "is_real",
    "short_repr",
]


class SettingError(ValueError):
    """A setting with a value that is not allowed; the message names both."""


class UnknownSettingError(TypeError, ValueError):
    """A keyword that is no setting. A TypeError, as Python's own for an unexpected keyword
    argument (clients such as torchrl probe keywords and expect one), and a ValueError, as the
    project's other bad settings."""


def short_repr(v: object, width: int = 40) -> str:
    """``repr(v)``, cut in the middle when longer than ``width`` (a 400-digit integer in a message)."""
    try:
        text = repr(v)
    except RecursionError:
        return f"a {type(v).__name__} nested too deep to print"
    return text if len(text) <= width else f"{text[: width // 2]}...{text[-8:]} ({len(text)} characters)"


def is_real(v: object) -> bool:
    """A real number: an int or float (numpy's too), not a bool (which Python counts as an int)."""
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool | np.bool_)


def is_finite(v: object) -> bool:
    """A finite real number (:func:`is_real`); an integer beyond a float's range (a 400-digit
    one) is not, rather than an OverflowError."""
    if not is_real(v):
        return False
    try:
        return math.isfinite(v)  # type: ignore[arg-type]
    except OverflowError:
        return False


def check_count(name: str, v: Any, lo: int = 1, hi: int | None = None) -> int:
    """``v`` as an int in [lo, hi]: an integer (numpy's too), never a bool, a string or a float."""
    if isinstance(v, bool | np.bool_) or not isinstance(v, int | np.integer):
        allowed = f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi}]"
        raise SettingError(f"{name} = {v!r}: allowed is {allowed}, got {type(v).__name__}")
    if v < lo or (hi is not None and v > hi):
        allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise SettingError(f"{name} = {v!r}: allowed is an integer {allowed}")
    return int(v)


def check_seeds(seed: Any, n: int) -> list[int | None]:
    """The per-env seeds of a batched reset: None, one integer (seed + i for env i, as
    Gymnasium's vector envs do) or a sequence of n integers or Nones."""
    if seed is None:
        return [None] * n
    if not isinstance(seed, str) and isinstance(seed, Sequence | np.ndarray):
        seeds = list(seed)
        if len(seeds) != n:
            raise SettingError(f"seed = {seed!r}: a list of seeds needs num_envs = {n} entries, got {len(seeds)}")
        for s in seeds:
            if s is not None:
                check_count("seed", s, 0)
        return [None if s is None else int(s) for s in seeds]
    base = check_count("seed", seed, 0)
    return [base + i for i in range(n)]
