"""Failure specifications and their effect on thrust and effectors.

A failure is a small frozen object; several combine into one fault table, a float64
row that the compiled kernels read (one row per aircraft in a batch). Specs can be
written as dicts (the env's ``reset(options={"failure": ...})`` format), validated
against the aircraft's travel limits, and drawn at random from a seeded generator.

Thesis models (chapter 4, 5.3): engine full thrust loss, linear over 5 s; rudder jam
at 2 deg; elevator jam at 8 and 0 deg.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numba import njit

from .params import AircraftParams
from .state import Ctrl

__all__ = [
    "N_FAULT",
    "SPEC_KEYS",
    "SURFACES",
    "EngineFailure",
    "Failure",
    "FailureError",
    "FailureSampler",
    "SurfaceJam",
    "combined_second",
    "compile_failures",
    "engine_state",
    "failures_to_spec",
    "jam_travel",
    "parse_failures",
]


class FailureError(ValueError):
    """A failure spec that makes no sense; the message says what is allowed."""


# fault-table layout: engine i (0, 1) at 3 i: onset, ramp, remaining;
# surface j (0..3 = de, da, dr, ih) at 6 + 2 j: onset, angle (NaN = freeze where it is)
N_FAULT = 14
_ENG0 = 0
_JAM0 = 6
SURFACES = ("elevator", "aileron", "rudder", "stabilizer")
_SURF_CHANNEL = {"elevator": Ctrl.de, "aileron": Ctrl.da, "rudder": Ctrl.dr, "stabilizer": Ctrl.ih}
_SURF_LIMITS = {"elevator": "de", "aileron": "da", "rudder": "dr", "stabilizer": "ih"}
FAILURE_TYPES = ("none", "engine_out", "elevator_jam", "aileron_jam", "rudder_jam", "stabilizer_jam")


@dataclasses.dataclass(frozen=True)
class EngineFailure:
    """Thrust loss of one engine: availability falls linearly from 1 to ``thrust_remaining``.

    Parameters
    ----------
    engine : 1 (left, y = -yT) or 2 (right).
    onset_s : time the loss starts, s.
    ramp_s : duration of the linear spool-down, s (thesis: 5 s). 0 is a step.
    thrust_remaining : fraction of thrust left once the ramp ends (0 = full loss).
        A full loss shuts the engine down, and it windmills (thesis eq. 2.32), its drag
        growing over the ramp; an engine left with some thrust keeps running and does
        not windmill (see ``dynamics.eom``).
    """

    engine: int
    onset_s: float = 10.0
    ramp_s: float = 5.0
    thrust_remaining: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.engine, int | np.integer) or isinstance(self.engine, bool) or self.engine not in (1, 2):
            raise FailureError(f"engine = {self.engine!r}: allowed engines are 1 (left) and 2 (right)")
        _check_time("onset_s", self.onset_s)
        _check_time("ramp_s", self.ramp_s)
        if not (_is_number(self.thrust_remaining) and 0.0 <= self.thrust_remaining <= 1.0):
            raise FailureError(f"thrust_remaining = {self.thrust_remaining!r}: allowed is a number in [0, 1]")

    @property
    def kind(self) -> str:
        return "engine_out"

    def to_spec(self) -> dict[str, Any]:
        return {
            "type": "engine_out",
            "onset_s": self.onset_s,
            "engine": self.engine,
            "ramp_s": self.ramp_s,
            "thrust_remaining": self.thrust_remaining,
            "angle_deg": None,
        }


@dataclasses.dataclass(frozen=True)
class SurfaceJam:
    """A control surface stuck at ``angle_rad`` (reached through its actuator), or frozen
    where it is at onset when ``angle_rad`` is None. A jammed surface ignores commands.

    Parameters
    ----------
    surface : "elevator", "aileron", "rudder" or "stabilizer".
    onset_s : time of the jam, s.
    angle_rad : jam angle, rad, within the surface's travel; None freezes it in place.
    """

    surface: str
    onset_s: float = 10.0
    angle_rad: float | None = None

    def __post_init__(self) -> None:
        if self.surface not in SURFACES:
            raise FailureError(f"surface = {self.surface!r}: allowed surfaces are {list(SURFACES)}")
        _check_time("onset_s", self.onset_s)
        if self.angle_rad is not None and not (_is_number(self.angle_rad) and math.isfinite(self.angle_rad)):
            raise FailureError(f"jam angle {self.angle_rad!r}: allowed is a finite angle or None (freeze)")

    @property
    def kind(self) -> str:
        return f"{self.surface}_jam"

    @property
    def channel(self) -> int:
        return int(_SURF_CHANNEL[self.surface])

    def to_spec(self) -> dict[str, Any]:
        angle = None if self.angle_rad is None else math.degrees(self.angle_rad)
        return {
            "type": self.kind,
            "onset_s": self.onset_s,
            "engine": None,
            "ramp_s": None,
            "thrust_remaining": None,
            "angle_deg": angle,
        }


Failure = EngineFailure | SurfaceJam


def _is_number(v: object) -> bool:
    return isinstance(v, int | float | np.floating | np.integer) and not isinstance(v, bool)


def _check_time(name: str, v: object) -> None:
    if not (_is_number(v) and math.isfinite(v) and v >= 0.0):
        raise FailureError(f"{name} = {v!r}: allowed is a finite number of seconds >= 0")


_ENGINE_KEYS = {"type", "engine", "onset_s", "ramp_s", "thrust_remaining"}
# every spec ``to_spec`` writes has these keys, None where one does not apply, so that specs of
# different failures stack (batched clients such as torchrl)
SPEC_KEYS = ("type", "onset_s", "engine", "ramp_s", "thrust_remaining", "angle_deg")
_JAM_KEYS = {"type", "angle_deg", "onset_s"}


def _one_from_spec(spec: Mapping[str, Any]) -> Failure | None:
    if not isinstance(spec, Mapping):
        raise FailureError(f"a failure spec must be a dict, got {type(spec).__name__}: {spec!r}")
    kind = spec.get("type")
    if kind not in FAILURE_TYPES:
        raise FailureError(f"failure type {kind!r} is unknown; allowed types: {list(FAILURE_TYPES)}")
    if kind == "none":
        extra = set(spec) - {"type"}
        if extra:
            raise FailureError(f"failure type 'none' takes no other keys, got {sorted(extra)}")
        return None
    allowed = _ENGINE_KEYS if kind == "engine_out" else _JAM_KEYS
    # the uniform form of ``to_spec`` (every key, None where it does not apply) reads back too
    spec = {k: v for k, v in spec.items() if k in allowed or not (v is None and k in SPEC_KEYS)}
    extra = set(spec) - allowed
    if extra:
        raise FailureError(f"unknown key(s) {sorted(extra)} for failure type {kind!r}; allowed: {sorted(allowed)}")
    if kind == "engine_out":
        if "engine" not in spec:
            raise FailureError("failure type 'engine_out' needs 'engine': 1 (left) or 2 (right)")
        kw = {k: spec[k] for k in ("onset_s", "ramp_s", "thrust_remaining") if k in spec}
        return EngineFailure(engine=spec["engine"], **kw)
    angle_deg = spec.get("angle_deg")
    if angle_deg is not None and not (_is_number(angle_deg) and math.isfinite(angle_deg)):
        raise FailureError(f"angle_deg = {angle_deg!r}: allowed is a finite number of degrees or null (freeze)")
    kw = {"onset_s": spec["onset_s"]} if "onset_s" in spec else {}
    return SurfaceJam(
        surface=kind[: -len("_jam")], angle_rad=None if angle_deg is None else math.radians(angle_deg), **kw
    )


def parse_failures(spec: Any) -> tuple[Failure, ...]:
    """Failures from a spec: None, a dict, a failure object, or a list of these (combined)."""
    if spec is None:
        return ()
    if isinstance(spec, EngineFailure | SurfaceJam):
        return (spec,)
    if isinstance(spec, Mapping):
        one = _one_from_spec(spec)
        return () if one is None else (one,)
    if isinstance(spec, Sequence) and not isinstance(spec, str):
        out: list[Failure] = []
        for item in spec:
            out.extend(parse_failures(item))
        return tuple(out)
    raise FailureError(f"a failure spec must be a dict or a list of dicts, got {type(spec).__name__}: {spec!r}")


def failures_to_spec(failures: Iterable[Failure]) -> list[dict[str, Any]]:
    """The dict form of failures (JSON-serialisable, every spec with the keys ``SPEC_KEYS``);
    [] for no failure."""
    return [f.to_spec() for f in failures]


def jam_travel(params: AircraftParams, surface: str) -> tuple[float, float]:
    """(min, max) travel of a surface, rad: the range its jam angle must lie in."""
    if surface not in SURFACES:
        raise FailureError(f"surface = {surface!r}: allowed surfaces are {list(SURFACES)}")
    lim = _SURF_LIMITS[surface]
    return getattr(params, f"{lim}_min"), getattr(params, f"{lim}_max")


def compile_failures(failures: Iterable[Failure], params: AircraftParams) -> np.ndarray:
    """The fault table (float64, length ``N_FAULT``) the kernels read.

    Raises
    ------
    FailureError
        If a jam angle lies outside its surface's travel, or two failures hit the same
        engine or surface.
    """
    row = np.full(N_FAULT, np.inf)
    row[_ENG0 + 2] = 1.0
    row[_ENG0 + 5] = 1.0
    row[_ENG0 + 1] = 0.0
    row[_ENG0 + 4] = 0.0
    for s in range(4):
        row[_JAM0 + 2 * s + 1] = np.nan
    seen: set[str] = set()
    for f in failures:
        key = f"engine {f.engine}" if isinstance(f, EngineFailure) else f.surface
        if key in seen:
            raise FailureError(f"two failures of the same {key}; allowed is at most one per engine or surface")
        seen.add(key)
        if isinstance(f, EngineFailure):
            i = _ENG0 + 3 * (f.engine - 1)
            row[i : i + 3] = (f.onset_s, f.ramp_s, f.thrust_remaining)
        else:
            lo, hi = jam_travel(params, f.surface)
            if f.angle_rad is not None and not lo <= f.angle_rad <= hi:
                raise FailureError(
                    f"{f.surface} jam angle {math.degrees(f.angle_rad):.3g} deg is outside the {f.surface}'s "
                    f"travel [{math.degrees(lo):.3g}, {math.degrees(hi):.3g}] deg"
                )
            j = _JAM0 + 2 * (f.channel - Ctrl.de)
            row[j] = f.onset_s
            row[j + 1] = np.nan if f.angle_rad is None else f.angle_rad
    return row


@njit(cache=True, inline="always")
def _engine_k(onset, ramp, remaining, t):
    if t <= onset:
        return 1.0
    if ramp <= 0.0 or t >= onset + ramp:
        return remaining
    return 1.0 - (1.0 - remaining) * (t - onset) / ramp


@njit(cache=True, inline="always")
def _engine_w(onset, ramp, remaining, t):
    # only an engine that loses all its thrust is shut down and windmills; its windmilling
    # drag grows as its thrust spools down (thesis eq. 2.32). An engine that keeps running at
    # reduced thrust does not windmill: its net thrust already includes its ram drag.
    if remaining > 0.0:
        return 0.0
    return 1.0 - _engine_k(onset, ramp, remaining, t)


@njit(cache=True, inline="always")
def engine_state(fault, t):
    """(k1, k2, w1, w2) at time t: thrust availability and windmilling fraction of each
    engine (``dynamics.eom``'s engine inputs)."""
    return (
        _engine_k(fault[0], fault[1], fault[2], t),
        _engine_k(fault[3], fault[4], fault[5], t),
        _engine_w(fault[0], fault[1], fault[2], t),
        _engine_w(fault[3], fault[4], fault[5], t),
    )


@njit(cache=True, inline="always")
def jam_onset(fault, channel):
    """Onset time of a jam on effector ``channel`` (2..5), inf if none."""
    return fault[_JAM0 + 2 * (channel - 2)]


@njit(cache=True, inline="always")
def jam_angle(fault, channel):
    """Jam angle of effector ``channel`` (rad), NaN for 'freeze where it is'."""
    return fault[_JAM0 + 2 * (channel - 2) + 1]


COMBINED_RUDDER_DEG = (-3.0, 3.0)


def combined_second(first: Mapping[str, Any], rng: np.random.Generator, ramp_s: float = 5.0) -> dict[str, Any]:
    """The second failure of a combined pair, at the first one's onset: a rudder jam within
    ``COMBINED_RUDDER_DEG`` after an engine loss, else a full loss of either engine (the rule
    the hard suite was drawn with)."""
    if first["type"] == "engine_out":
        lo, hi = COMBINED_RUDDER_DEG
        return {"type": "rudder_jam", "angle_deg": round(float(rng.uniform(lo, hi)), 4), "onset_s": first["onset_s"]}
    return {
        "type": "engine_out",
        "engine": int(rng.integers(1, 3)),
        "onset_s": first["onset_s"],
        "ramp_s": ramp_s,
        "thrust_remaining": 0.0,
    }


@dataclasses.dataclass(frozen=True)
class FailureSampler:
    """Random failures drawn from a seeded generator (the env's ``np_random``).

    Parameters
    ----------
    types : failure types to draw from, with ``probabilities`` (uniform if None).
    onset_range_s : (lo, hi) onset time, s.
    engine_ramp_s : spool-down time of an engine loss, s.
    thrust_remaining_range : (lo, hi) thrust left after an engine loss (0 = full loss).
    jam_range_deg : per surface, (lo, hi) of the jam angle; includes the thesis cases
        (rudder 2 deg, elevator 8 and 0 deg).
    combined_probability : probability of a second failure at the same onset
        (:func:`combined_second`).
    """

    types: tuple[str, ...] = ("engine_out", "rudder_jam", "elevator_jam")
    probabilities: tuple[float, ...] | None = None
    onset_range_s: tuple[float, float] = (5.0, 15.0)
    engine_ramp_s: float = 5.0
    thrust_remaining_range: tuple[float, float] = (0.0, 0.0)
    combined_probability: float = 0.0
    jam_range_deg: Mapping[str, tuple[float, float]] = dataclasses.field(
        default_factory=lambda: {
            "rudder": (-8.0, 8.0),
            "elevator": (-2.0, 10.0),
            "aileron": (-5.0, 5.0),
            "stabilizer": (-3.0, 1.0),
        }
    )

    def __post_init__(self) -> None:
        if not self.types:
            raise FailureError("types is empty: allowed is at least one failure type (or 'none')")
        for t in self.types:
            if t not in FAILURE_TYPES:
                raise FailureError(f"failure type {t!r} is unknown; allowed types: {list(FAILURE_TYPES)}")
        if self.probabilities is not None:
            pr = np.asarray(self.probabilities, dtype=float)
            if pr.shape != (len(self.types),) or np.any(pr < 0) or not np.isclose(pr.sum(), 1.0):
                raise FailureError(
                    f"probabilities {self.probabilities!r} must be {len(self.types)} non-negative numbers summing to 1"
                )
        lo, hi = self.onset_range_s
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
            raise FailureError(f"onset_range_s {self.onset_range_s!r}: allowed is finite 0 <= lo <= hi (s)")
        _check_time("engine_ramp_s", self.engine_ramp_s)
        if not 0.0 <= self.combined_probability <= 1.0:
            raise FailureError(f"combined_probability {self.combined_probability!r}: allowed is a number in [0, 1]")
        lo, hi = self.thrust_remaining_range
        if not 0 <= lo <= hi <= 1:
            raise FailureError(f"thrust_remaining_range {self.thrust_remaining_range!r}: allowed is 0 <= lo <= hi <= 1")
        for surf, (lo, hi) in self.jam_range_deg.items():
            if surf not in SURFACES or not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise FailureError(f"jam_range_deg[{surf!r}] = {(lo, hi)!r}: surfaces are {list(SURFACES)}, lo <= hi")
        if self.probabilities is not None:  # Generator.choice's cumulative distribution, computed once
            cdf = np.asarray(self.probabilities, dtype=float).cumsum()
            cdf /= cdf[-1]
            object.__setattr__(self, "_cdf", cdf)

    def _draw_type(self, rng: np.random.Generator) -> str:
        """``types[rng.choice(len(types), p=probabilities)]``, drawing the same numbers without
        choice's per-call checks (a third of a reset's sampling; equality tested)."""
        if self.probabilities is None:
            return self.types[int(rng.integers(0, len(self.types)))]
        return self.types[int(self._cdf.searchsorted(rng.random(), side="right"))]

    def sample(self, rng: np.random.Generator) -> dict[str, Any] | list[dict[str, Any]]:
        """One failure spec drawn from ``rng``: a dict, or with ``combined_probability`` a
        list of two (the draw for the second happens only when that probability is above 0,
        so other samplers keep their sequences)."""
        kind = self._draw_type(rng)
        onset = float(rng.uniform(*self.onset_range_s))
        if kind == "none":
            return {"type": "none"}
        if kind == "engine_out":
            first = {
                "type": "engine_out",
                "engine": int(rng.integers(1, 3)),
                "onset_s": onset,
                "ramp_s": self.engine_ramp_s,
                "thrust_remaining": float(rng.uniform(*self.thrust_remaining_range)),
            }
        else:
            lo, hi = self.jam_range_deg[kind[: -len("_jam")]]
            first = {"type": kind, "angle_deg": float(rng.uniform(lo, hi)), "onset_s": onset}
        if self.combined_probability > 0.0 and rng.uniform() < self.combined_probability:
            return [first, combined_second(first, rng, self.engine_ramp_s)]
        return first
