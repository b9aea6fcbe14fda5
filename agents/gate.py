"""The residual agent's envelope gate (``residual_gate``), without torch: ``train.py`` checks the
setting before it imports the learning stack, and the residual wrapper applies it.

A residual agent's correction is useful where its base fails, and costs tracking everywhere
else: a correction learned to be zero elsewhere is zero only as far as the learning got it
there, and the exploration noise needed to find the rare correction that saves a scenario
is paid on every step. The gate lets the correction through only near the edges of the flight
envelope, where the base's failures happen: a weight ``w`` in [0, 1] per aircraft and step,
from the measured angle of attack, bank, pitch rate and roll rate (the observation's, noise
included),

    w = clip(max_k (|v_k| - on_k) / (full_k - on_k), 0, 1),

over the variables the gate names (the angle of attack signed, on its stall side; the others by
magnitude). The rates see what precedes a loss that starts far from the envelope's edges: the
pitch-up right after an elevator jam, a roll oscillation that grows for tens of seconds before
the bank reaches its limit. The correction sent is ``w`` times the agent's. Inside every ``on``
the base flies alone, to the bit; beyond a variable's ``full`` the whole correction acts.

The gate opens at once and closes slowly: ``w`` is the larger of that value and the last
step's ``w`` less ``dt / release_s`` (default :data:`RELEASE_S`), so a fully open gate closes
over ``release_s`` seconds, and closes to exactly 0. A gust's angle of attack lasts a
fraction of a second, and a correction that switched with it would chatter; a recovery the
correction started is not handed back to the base mid-way.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from fault_aircraft_env.checks import is_real
from fault_aircraft_env.task import OBS_LABELS, OBS_SCALE

__all__ = ["GATE_ALLOWED", "GATE_VARIABLES", "EnvelopeGate", "check_gate", "is_gate"]

#: the gate's variables: the observation entry each is read from, and whether by magnitude
GATE_VARIABLES: dict[str, tuple[int, bool]] = {
    "alpha_deg": (OBS_LABELS.index("alpha"), False),
    "bank_deg": (OBS_LABELS.index("phi"), True),
    "pitch_rate_deg_s": (OBS_LABELS.index("q"), True),
    "roll_rate_deg_s": (OBS_LABELS.index("p"), True),
}
_MAX_DEG = 90.0
RELEASE_S = 5.0  # s
_MAX_RELEASE_S = 600.0
GATE_ALLOWED = (
    f"null (off), or a mapping of one or more of {', '.join(GATE_VARIABLES)} to [on, full], "
    f"0 <= on < full <= {_MAX_DEG:g} (degrees, degrees per second), and optionally release_s: "
    f"a number in [0, {_MAX_RELEASE_S:g}] (s, default {RELEASE_S:g})"
)


def is_gate(spec: Any) -> bool:
    """Whether ``spec`` is an allowed ``residual_gate``: None, or a non-empty mapping of gate
    variables to ``[on, full]`` pairs of real numbers with ``0 <= on < full <= 90``, and
    optionally ``release_s`` in [0, 600]."""
    if spec is None:
        return True
    if not isinstance(spec, Mapping):
        return False
    variables = {k: v for k, v in spec.items() if k != "release_s"}
    if not variables or not set(variables) <= set(GATE_VARIABLES):
        return False
    release = spec.get("release_s", RELEASE_S)
    if not is_real(release) or not 0.0 <= release <= _MAX_RELEASE_S:
        return False
    for pair in variables.values():
        if not isinstance(pair, list | tuple) or len(pair) != 2 or not all(is_real(v) for v in pair):
            return False
        on, full = pair
        if not 0.0 <= on < full <= _MAX_DEG:
            return False
    return True


class EnvelopeGate:
    """The weight of a residual correction for a batch of envs, step by step (the module
    docstring). ``spec`` maps gate variables to ``(on, full)`` in degrees (per second), and
    may give ``release_s``; ``dt`` is the control step (s)."""

    def __init__(self, spec: Mapping[str, Any], dt: float):
        self.release_s = float(spec.get("release_s", RELEASE_S))
        ranges = {key: pair for key, pair in spec.items() if key != "release_s"}
        self.spec = {key: (float(on), float(full)) for key, (on, full) in ranges.items()}
        self._release = dt / self.release_s if self.release_s > 0.0 else 1.0  # per step
        self._last: np.ndarray | None = None
        self._index = np.array([GATE_VARIABLES[k][0] for k in self.spec])
        self._magnitude = np.array([GATE_VARIABLES[k][1] for k in self.spec])
        to_obs = np.array([math.radians(1.0) / OBS_SCALE[i] for i in self._index])
        self._on = np.array([on for on, _ in self.spec.values()]) * to_obs
        self._span = np.array([full - on for on, full in self.spec.values()]) * to_obs

    def weight(self, obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """``(n,)`` weights in [0, 1] for ``(n, N_OBS)`` raw observations; ``starts`` marks the
        envs whose episode this observation begins (their gate starts closed)."""
        v = np.asarray(obs, dtype=np.float64)[:, self._index]
        v = np.where(self._magnitude, np.abs(v), v)
        w = np.clip(((v - self._on) / self._span).max(axis=1), 0.0, 1.0)
        last = self._last
        if last is None or last.shape != w.shape:
            last = np.zeros_like(w)
        held = np.where(np.asarray(starts, dtype=bool), 0.0, np.maximum(last - self._release, 0.0))
        self._last = np.maximum(w, held)
        return self._last.astype(np.float32)


def check_gate(spec: Any) -> Any:
    """``spec`` if it is an allowed ``residual_gate`` (None: off), else a ValueError naming it
    and what is allowed."""
    if not is_gate(spec):
        raise ValueError(f"residual_gate = {spec!r}: allowed is {GATE_ALLOWED}")
    return spec
