"""Failure specifications and their effect on thrust and effectors.

A failure is a small frozen object; several combine into one fault table, a float64
row that the compiled kernels read (one row per aircraft in a batch). Specs can be
written as dicts (the env's ``reset(options={"failure": ...})`` format), validated
against the aircraft's travel limits, and drawn at random from a seeded generator.

Thesis models (chapter 4, 5.3): engine full thrust loss, linear over 5 s; rudder jam
at 2 deg; elevator jam at 8 and 0 deg. Beyond the thesis, damage that changes the
aircraft itself (``fault_aircraft_env.damage`` holds its physics, docs/aircraft.md its
sources): loss of a surface's effectiveness, icing, a c.g. shift, loss of part of the
vertical tail, loss of a wing tip. Jams and engine losses are *detected* failures (the
observation's flags rise for them); damage raises no flag, as in the accidents it models.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numba import njit

from .checks import is_finite, is_real, short_repr
from .params import AircraftParams
from .state import Ctrl
from .wing_tip import tip_loss

__all__ = [
    "COMPOSITE_TYPES",
    "DAMAGE_TYPES",
    "FRONTIER_FAMILIES",
    "F_CG0",
    "F_EFF0",
    "F_HAS_DAMAGE",
    "F_ICE0",
    "F_TIP0",
    "F_VT0",
    "N_FAULT",
    "SPEC_KEYS",
    "SURFACES",
    "CgShift",
    "Damage",
    "EffectivenessLoss",
    "EngineFailure",
    "Failure",
    "FailureError",
    "FailureSampler",
    "Icing",
    "SurfaceJam",
    "VerticalTailLoss",
    "WingTipLoss",
    "combined_second",
    "compile_failures",
    "engine_state",
    "failures_to_spec",
    "frontier_failure",
    "hydraulic_loss",
    "jam_travel",
    "parse_failures",
]


class FailureError(ValueError):
    """A failure spec that makes no sense; the message says what is allowed."""


# fault-table layout: engine i (0, 1) at 3 i: onset, ramp, remaining;
# surface j (0..3 = de, da, dr, ih) at 6 + 2 j: onset, angle (NaN = freeze where it is);
# then the damage (read by ``damage.apply_damage``): effectiveness of surface j at 14 + 2 j
# (onset, k); icing at 22 (onset, growth, eta, location: ICING_LOCATIONS' index); c.g. shift
# at 26 (onset, growth, dx, dy); vertical tail loss at 30 (onset, fraction); wing tip loss at
# 32 (onset, side -1 left / +1 right, span fraction, then what ``damage.tip_loss`` gives for it:
# lift lost, rolling moment per unit wing lift, roll damping lost, aileron power lost, mass
# lost as a share of the aircraft's, the lost part's centroid x (m) and y / (b/2)); at 42, 1 if
# the row holds any damage (the kernels' fast test)
_ENG0 = 0
_JAM0 = 6
F_EFF0 = 14
F_ICE0 = 22
F_CG0 = 26
F_VT0 = 30
F_TIP0 = 32
F_HAS_DAMAGE = 42
N_FAULT = 43
#: where the ice is, after the three published Twin Otter sets (``damage.ICING_FACTORS``)
ICING_LOCATIONS = ("all", "wing", "tail")
SURFACES = ("elevator", "aileron", "rudder", "stabilizer")
_SURF_CHANNEL = {"elevator": Ctrl.de, "aileron": Ctrl.da, "rudder": Ctrl.dr, "stabilizer": Ctrl.ih}
_SURF_LIMITS = {"elevator": "de", "aileron": "da", "rudder": "dr", "stabilizer": "ih"}
DAMAGE_TYPES = ("effectiveness_loss", "icing", "cg_shift", "vertical_tail_loss", "wing_tip_loss")
FAILURE_TYPES = (
    "none",
    "engine_out",
    "elevator_jam",
    "aileron_jam",
    "rudder_jam",
    "stabilizer_jam",
    *DAMAGE_TYPES,
)
#: failure families a sampler draws whole (``FailureSampler(types=...)``): severe damage with
#: a second failure, and the total hydraulic loss: the cases that part the references (the
#: frontier suite and task)
FRONTIER_FAMILIES = (
    "tip_and_engine",
    "fin_and_engine",
    "weak_elevator_aft_cg",
    "icing_then_elevator_jam",
    "rudder_and_engine",
    "hydraulic_loss",
)
#: failure specs that stand for several failures at once (``parse_failures`` expands them):
#: ``hydraulic_loss`` (every surface actuator loses its pressure, :func:`hydraulic_loss`)
COMPOSITE_TYPES = ("hydraulic_loss",)
#: where a surface without hydraulic pressure floats, rad: its trail position, taken as the
#: faired one (0). A free surface floats at delta = -(Ch_alpha / Ch_delta) alpha_local (Etkin
#: and Reid, Dynamics of Flight, the free-elevator hinge moment); this model has no hinge-moment
#: data, and in trimmed cruise the tail's and the fin's local incidences are near zero.
HYDRAULIC_TRAIL_RAD = {"elevator": 0.0, "aileron": 0.0, "rudder": 0.0}
# bounds of the damage specs: beyond them the models leave the range their sources cover
ICING_ETA_MAX = 0.3  # Bragg et al.'s severity scale; 0.2 is a severe encounter (docs/aircraft.md)
CG_SHIFT_MAX_M = (2.0, 1.0)  # |dx|, |dy|: about half the mean chord, and a quarter of the fuselage width
WING_TIP_SPAN_MAX = 0.5  # of the semi-span: the tip-loss table's end; beyond half a wing the aircraft is gone
WING_SIDES = ("left", "right")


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
            raise FailureError(f"engine = {short_repr(self.engine)}: allowed engines are 1 (left) and 2 (right)")
        _check_time("onset_s", self.onset_s)
        _check_time("ramp_s", self.ramp_s)
        if not (is_real(self.thrust_remaining) and 0.0 <= self.thrust_remaining <= 1.0):
            raise FailureError(f"thrust_remaining = {short_repr(self.thrust_remaining)}: allowed is a number in [0, 1]")

    @property
    def kind(self) -> str:
        return "engine_out"

    @property
    def detected_channel(self) -> int:
        """The effector channel whose detection flag this failure raises (its throttle)."""
        return self.engine - 1

    def to_spec(self) -> dict[str, Any]:
        return _uniform(
            type="engine_out",
            onset_s=self.onset_s,
            engine=self.engine,
            ramp_s=self.ramp_s,
            thrust_remaining=self.thrust_remaining,
        )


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
            raise FailureError(f"surface = {short_repr(self.surface)}: allowed surfaces are {list(SURFACES)}")
        _check_time("onset_s", self.onset_s)
        if self.angle_rad is not None and not (is_finite(self.angle_rad)):
            raise FailureError(f"jam angle {short_repr(self.angle_rad)}: allowed is a finite angle or None (freeze)")

    @property
    def kind(self) -> str:
        return f"{self.surface}_jam"

    @property
    def channel(self) -> int:
        return int(_SURF_CHANNEL[self.surface])

    @property
    def detected_channel(self) -> int:
        return self.channel

    def to_spec(self) -> dict[str, Any]:
        angle = None if self.angle_rad is None else math.degrees(self.angle_rad)
        return _uniform(type=self.kind, onset_s=self.onset_s, angle_deg=angle)


def _check_fraction(name: str, v: Any, hi: float = 1.0) -> None:
    if not (is_real(v) and 0.0 <= v <= hi):
        raise FailureError(f"{name} = {short_repr(v)}: allowed is a number in [0, {hi:g}]")


@dataclasses.dataclass(frozen=True)
class EffectivenessLoss:
    """A surface that still moves, with its control derivatives scaled by ``effectiveness``
    (part of it shot away, a hydraulic loss). 1 is the healthy surface, 0 a surface that
    moves to no effect. Undetected: nothing tells the controller.

    Parameters
    ----------
    surface : "elevator", "aileron", "rudder" or "stabilizer".
    effectiveness : k in [0, 1].
    onset_s : time the loss happens (a step), s.
    """

    surface: str
    effectiveness: float
    onset_s: float = 10.0

    def __post_init__(self) -> None:
        if self.surface not in SURFACES:
            raise FailureError(f"surface = {short_repr(self.surface)}: allowed surfaces are {list(SURFACES)}")
        _check_fraction("effectiveness", self.effectiveness)
        _check_time("onset_s", self.onset_s)

    kind = "effectiveness_loss"
    detected_channel = None

    @property
    def is_trivial(self) -> bool:
        """True if this damage changes nothing (the model is then the intact one, bit for bit)."""
        return self.effectiveness == 1.0

    @property
    def channel(self) -> int:
        return int(_SURF_CHANNEL[self.surface])

    def to_spec(self) -> dict[str, Any]:
        return _uniform(type=self.kind, onset_s=self.onset_s, surface=self.surface, effectiveness=self.effectiveness)


@dataclasses.dataclass(frozen=True)
class Icing:
    """Ice accretion after Bragg et al. (AIAA 2000-0360): each affected derivative C becomes
    (1 + eta k'_C) C, the stall angle of attack falls and the drag rises
    (``damage.ICING_FACTORS``). Severity grows linearly from 0 to ``eta`` over ``growth_s``.

    Parameters
    ----------
    eta : icing severity in [0, ICING_ETA_MAX] (0.2: a severe encounter).
    onset_s : time the accretion starts, s.
    growth_s : time over which it builds up to ``eta``, s (0 is a step).
    location : "all" (the whole aircraft), "wing" or "tail" (the ice-contaminated tailplane):
        the published Twin Otter set of that name.
    """

    eta: float
    onset_s: float = 10.0
    growth_s: float = 30.0
    location: str = "all"

    def __post_init__(self) -> None:
        if self.location not in ICING_LOCATIONS:
            locations = list(ICING_LOCATIONS)
            raise FailureError(f"location = {short_repr(self.location)}: allowed icing locations are {locations}")
        _check_fraction("eta", self.eta, ICING_ETA_MAX)
        _check_time("onset_s", self.onset_s)
        _check_time("growth_s", self.growth_s)

    kind = "icing"
    detected_channel = None

    @property
    def is_trivial(self) -> bool:
        """True if this damage changes nothing (the model is then the intact one, bit for bit)."""
        return self.eta == 0.0

    def to_spec(self) -> dict[str, Any]:
        return _uniform(
            type=self.kind, onset_s=self.onset_s, eta=self.eta, growth_s=self.growth_s, location=self.location
        )


@dataclasses.dataclass(frozen=True)
class CgShift:
    """The centre of gravity moving by (dx, dy) in body axes (cargo or fuel shifting): dx
    forward positive, dy to the right positive, m. The moment arms of every force change
    with it (``dynamics.eom``'s moment transfer), so Cm_alpha, the trim and, for dy != 0, a
    rolling moment follow. Grows linearly over ``growth_s``.

    Parameters
    ----------
    dx_m, dy_m : shift, m, with ``|dx| <= 2`` m and ``|dy| <= 1`` m (``CG_SHIFT_MAX_M``).
    onset_s : time the shift starts, s.
    growth_s : time it takes, s (0 is a step).
    """

    dx_m: float
    dy_m: float = 0.0
    onset_s: float = 10.0
    growth_s: float = 10.0

    def __post_init__(self) -> None:
        for name, v, lim in (("dx_m", self.dx_m, CG_SHIFT_MAX_M[0]), ("dy_m", self.dy_m, CG_SHIFT_MAX_M[1])):
            if not (is_finite(v) and abs(v) <= lim):
                raise FailureError(f"{name} = {short_repr(v)}: allowed is a number of metres in [{-lim:g}, {lim:g}]")
        _check_time("onset_s", self.onset_s)
        _check_time("growth_s", self.growth_s)

    kind = "cg_shift"
    detected_channel = None

    @property
    def is_trivial(self) -> bool:
        """True if this damage changes nothing (the model is then the intact one, bit for bit)."""
        return self.dx_m == 0.0 and self.dy_m == 0.0

    def to_spec(self) -> dict[str, Any]:
        return _uniform(type=self.kind, onset_s=self.onset_s, growth_s=self.growth_s, dx_m=self.dx_m, dy_m=self.dy_m)


@dataclasses.dataclass(frozen=True)
class VerticalTailLoss:
    """Part of the fin and rudder lost (JAL 123, American 587): the fin's share of the
    directional derivatives and ``fraction`` of the rudder's go, with the fin's mass.

    Parameters
    ----------
    fraction : share of the fin lost, in [0, 1].
    onset_s : time of the loss (a step), s.
    """

    fraction: float
    onset_s: float = 10.0

    def __post_init__(self) -> None:
        _check_fraction("fraction", self.fraction)
        _check_time("onset_s", self.onset_s)

    kind = "vertical_tail_loss"
    detected_channel = None

    @property
    def is_trivial(self) -> bool:
        """True if this damage changes nothing (the model is then the intact one, bit for bit)."""
        return self.fraction == 0.0

    def to_spec(self) -> dict[str, Any]:
        return _uniform(type=self.kind, onset_s=self.onset_s, fraction=self.fraction)


@dataclasses.dataclass(frozen=True)
class WingTipLoss:
    """The outer ``span_fraction`` of one wing lost: lift and roll damping fall, a rolling
    moment toward the damaged side appears, the aileron on that side loses what it had
    there, and the mass, inertia (a product Ixy with it) and c.g. change (a vortex-lattice
    table over this wing, ``damage.tip_loss``).

    Parameters
    ----------
    side : "left" or "right".
    span_fraction : share of the semi-span lost, in [0, WING_TIP_SPAN_MAX].
    onset_s : time of the loss (a step), s.
    """

    side: str
    span_fraction: float
    onset_s: float = 10.0

    def __post_init__(self) -> None:
        if self.side not in WING_SIDES:
            raise FailureError(f"side = {short_repr(self.side)}: allowed sides are {list(WING_SIDES)}")
        _check_fraction("span_fraction", self.span_fraction, WING_TIP_SPAN_MAX)
        _check_time("onset_s", self.onset_s)

    kind = "wing_tip_loss"
    detected_channel = None

    @property
    def is_trivial(self) -> bool:
        """True if this damage changes nothing (the model is then the intact one, bit for bit)."""
        return self.span_fraction == 0.0

    def to_spec(self) -> dict[str, Any]:
        return _uniform(type=self.kind, onset_s=self.onset_s, side=self.side, span_fraction=self.span_fraction)


Damage = EffectivenessLoss | Icing | CgShift | VerticalTailLoss | WingTipLoss
Failure = EngineFailure | SurfaceJam | Damage
_DAMAGE_CLASSES = {c.kind: c for c in (EffectivenessLoss, Icing, CgShift, VerticalTailLoss, WingTipLoss)}


def _check_time(name: str, v: Any) -> None:
    if not (is_finite(v) and v >= 0.0):
        raise FailureError(f"{name} = {short_repr(v)}: allowed is a finite number of seconds >= 0")


_ENGINE_KEYS = {"type", "engine", "onset_s", "ramp_s", "thrust_remaining"}
# every spec ``to_spec`` writes has these keys, None where one does not apply, so that specs of
# different failures stack (batched clients such as torchrl)
SPEC_KEYS = (
    "type",
    "onset_s",
    "engine",
    "ramp_s",
    "thrust_remaining",
    "angle_deg",
    "surface",
    "effectiveness",
    "eta",
    "growth_s",
    "location",
    "dx_m",
    "dy_m",
    "fraction",
    "side",
    "span_fraction",
)
_JAM_KEYS = {"type", "angle_deg", "onset_s"}


def _uniform(**given: Any) -> dict[str, Any]:
    return {k: given.get(k) for k in SPEC_KEYS}


def _damage_keys(cls) -> set[str]:
    return {"type"} | {f.name for f in dataclasses.fields(cls)}


def _one_from_spec(spec: Mapping[str, Any]) -> Failure | None:
    if not isinstance(spec, Mapping):
        raise FailureError(f"a failure spec must be a dict, got {type(spec).__name__}: {short_repr(spec)}")
    kind = spec.get("type")
    if kind not in FAILURE_TYPES:
        allowed_types = [*FAILURE_TYPES, *COMPOSITE_TYPES]
        raise FailureError(f"failure type {short_repr(kind)} is unknown; allowed types: {allowed_types}")
    if kind == "none":
        extra = set(spec) - {"type"}
        if extra:
            raise FailureError(f"failure type 'none' takes no other keys, got {sorted(extra, key=str)}")
        return None
    if kind in _DAMAGE_CLASSES:
        cls = _DAMAGE_CLASSES[kind]
        allowed = _damage_keys(cls)
    else:
        allowed = _ENGINE_KEYS if kind == "engine_out" else _JAM_KEYS
    # the uniform form of ``to_spec`` (every key, None where it does not apply) reads back too
    spec = {k: v for k, v in spec.items() if k in allowed or not (v is None and k in SPEC_KEYS)}
    extra = set(spec) - allowed
    if extra:
        unknown = sorted(extra, key=str)  # str: a spec's keys may be of several types
        raise FailureError(f"unknown key(s) {unknown} for failure type {kind!r}; allowed: {sorted(allowed)}")
    if kind in _DAMAGE_CLASSES:
        required = [f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING]
        missing = [k for k in required if k not in spec]
        if missing:
            raise FailureError(f"failure type {kind!r} needs {missing}; allowed keys: {sorted(allowed)}")
        return cls(**{k: v for k, v in spec.items() if k != "type"})
    if kind == "engine_out":
        if "engine" not in spec:
            raise FailureError("failure type 'engine_out' needs 'engine': 1 (left) or 2 (right)")
        kw = {k: spec[k] for k in ("onset_s", "ramp_s", "thrust_remaining") if k in spec}
        return EngineFailure(engine=spec["engine"], **kw)
    angle_deg = spec.get("angle_deg")
    if angle_deg is not None and not is_finite(angle_deg):
        raise FailureError(
            f"angle_deg = {short_repr(angle_deg)}: allowed is a finite number of degrees or null (freeze)"
        )
    kw = {"onset_s": spec["onset_s"]} if "onset_s" in spec else {}
    return SurfaceJam(
        surface=kind[: -len("_jam")], angle_rad=None if angle_deg is None else math.radians(angle_deg), **kw
    )


#: how deep lists of failure specs may nest (a list of lists of specs is combined as one)
MAX_SPEC_DEPTH = 8


def parse_failures(spec: Any, _depth: int = 0) -> tuple[Failure, ...]:
    """Failures from a spec: None, a dict, a failure object, or a list of these (combined)."""
    if _depth > MAX_SPEC_DEPTH:
        raise FailureError(
            f"a failure spec nested more than {MAX_SPEC_DEPTH} lists deep; allowed is a dict or a list of dicts"
        )
    if spec is None:
        return ()
    if isinstance(spec, EngineFailure | SurfaceJam | Damage):
        return (spec,)
    if isinstance(spec, Mapping) and spec.get("type") == "hydraulic_loss":
        extra = sorted(set(spec) - {"type", "onset_s"}, key=str)
        if extra:
            allowed = ["onset_s", "type"]
            raise FailureError(f"unknown key(s) {extra} for failure type 'hydraulic_loss'; allowed: {allowed}")
        return hydraulic_loss(spec.get("onset_s", 10.0))
    if isinstance(spec, Mapping):
        one = _one_from_spec(spec)
        return () if one is None else (one,)
    if isinstance(spec, Sequence) and not isinstance(spec, str):
        out: list[Failure] = []
        for item in spec:
            out.extend(parse_failures(item, _depth + 1))
        return tuple(out)
    raise FailureError(
        f"a failure spec must be a dict or a list of dicts, got {type(spec).__name__}: {short_repr(spec)}"
    )


def frontier_failure(family: str, onset_s: float, rng: np.random.Generator, ramp_s: float = 5.0) -> list[dict]:
    """One failure of a ``FRONTIER_FAMILIES`` family at ``onset_s``, drawn from ``rng``:

    - ``tip_and_engine``: a 15-30 % wing tip loss with an engine loss;
    - ``fin_and_engine``: 50-80 % of the fin lost with an engine loss;
    - ``weak_elevator_aft_cg``: the elevator at 15-35 % effectiveness with the c.g. moving
      0.6-1.2 m aft over 0-10 s;
    - ``icing_then_elevator_jam``: severe icing (eta 0.15-0.2, 10-30 s to build) and 5-15 s
      later an elevator jam at -2..8 deg;
    - ``rudder_and_engine``: the rudder jammed 4-8 deg either way with an engine loss;
    - ``hydraulic_loss``: a total hydraulic loss (:func:`hydraulic_loss`), the throttles left.
    """

    def u(lo: float, hi: float) -> float:
        return round(float(rng.uniform(lo, hi)), 4)

    onset = round(float(onset_s), 4)

    def engine() -> dict[str, Any]:
        return {"type": "engine_out", "engine": int(rng.integers(1, 3)), "onset_s": onset, "ramp_s": ramp_s}

    if family == "tip_and_engine":
        side = WING_SIDES[int(rng.integers(0, 2))]
        return [{"type": "wing_tip_loss", "side": side, "span_fraction": u(0.15, 0.3), "onset_s": onset}, engine()]
    if family == "fin_and_engine":
        return [{"type": "vertical_tail_loss", "fraction": u(0.5, 0.8), "onset_s": onset}, engine()]
    if family == "weak_elevator_aft_cg":
        weak = {"type": "effectiveness_loss", "surface": "elevator", "effectiveness": u(0.15, 0.35), "onset_s": onset}
        return [weak, {"type": "cg_shift", "dx_m": -u(0.6, 1.2), "onset_s": onset, "growth_s": u(0.0, 10.0)}]
    if family == "icing_then_elevator_jam":
        ice = {"type": "icing", "eta": u(0.15, 0.2), "growth_s": u(10.0, 30.0), "onset_s": onset}
        return [ice, {"type": "elevator_jam", "angle_deg": u(-2.0, 8.0), "onset_s": round(onset + u(5.0, 15.0), 4)}]
    if family == "rudder_and_engine":
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        return [{"type": "rudder_jam", "angle_deg": round(sign * u(4.0, 8.0), 4), "onset_s": onset}, engine()]
    if family == "hydraulic_loss":
        return [{"type": "hydraulic_loss", "onset_s": onset}]
    raise FailureError(f"failure family {short_repr(family)} is unknown; allowed: {list(FRONTIER_FAMILIES)}")


def hydraulic_loss(onset_s: float = 10.0) -> tuple[SurfaceJam, ...]:
    """Total hydraulic loss at ``onset_s`` (``{"type": "hydraulic_loss"}``), as in the DHL
    Baghdad A300 (2003) and United 232 DC-10 (1989) cases: the elevator, ailerons and rudder
    float to their trail position (``HYDRAULIC_TRAIL_RAD``), reached at their actuators' rate
    as the pressure bleeds off; the stabilizer's screw jack holds it where it stands; the
    throttles are all that is left. Each surface's detection flag rises, as a pressure
    warning would."""
    _check_time("onset_s", onset_s)
    floating = tuple(SurfaceJam(s, onset_s, angle) for s, angle in HYDRAULIC_TRAIL_RAD.items())
    return (*floating, SurfaceJam("stabilizer", onset_s, None))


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
        engine or surface (or two damages of one kind, but for one effectiveness loss
        per surface).
    """
    row = np.full(N_FAULT, np.inf)
    row[_ENG0 + 2] = 1.0
    row[_ENG0 + 5] = 1.0
    row[_ENG0 + 1] = 0.0
    row[_ENG0 + 4] = 0.0
    for s in range(4):
        row[_JAM0 + 2 * s + 1] = np.nan
        row[F_EFF0 + 2 * s + 1] = 1.0
    row[F_ICE0 + 1 : F_ICE0 + 4] = 0.0
    row[F_CG0 + 1 : F_CG0 + 4] = 0.0
    row[F_VT0 + 1] = 0.0
    row[F_TIP0 + 1 : F_TIP0 + 10] = 0.0
    row[F_HAS_DAMAGE] = 0.0
    seen: set[str] = set()
    for f in failures:
        if isinstance(f, EngineFailure):
            key = f"engine {f.engine}"
        elif isinstance(f, SurfaceJam):
            key = f.surface
        elif isinstance(f, EffectivenessLoss):
            key = f"{f.surface} effectiveness"
        else:
            key = f.kind.replace("_", " ")
        if key in seen:
            raise FailureError(
                f"two failures of the same {key}; allowed is at most one per engine, surface or kind of damage"
            )
        seen.add(key)
        if isinstance(f, EngineFailure):
            i = _ENG0 + 3 * (f.engine - 1)
            row[i : i + 3] = (f.onset_s, f.ramp_s, f.thrust_remaining)
        elif isinstance(f, SurfaceJam):
            lo, hi = jam_travel(params, f.surface)
            if f.angle_rad is not None and not lo <= f.angle_rad <= hi:
                raise FailureError(
                    f"{f.surface} jam angle {math.degrees(f.angle_rad):.3g} deg is outside the {f.surface}'s "
                    f"travel [{math.degrees(lo):.3g}, {math.degrees(hi):.3g}] deg"
                )
            j = _JAM0 + 2 * (f.channel - Ctrl.de)
            row[j] = f.onset_s
            row[j + 1] = np.nan if f.angle_rad is None else f.angle_rad
        elif not f.is_trivial:  # a damage that changes nothing leaves the row (and the integration) intact
            row[F_HAS_DAMAGE] = 1.0
            if isinstance(f, EffectivenessLoss):
                j = F_EFF0 + 2 * (f.channel - Ctrl.de)
                row[j : j + 2] = (f.onset_s, f.effectiveness)
            elif isinstance(f, Icing):
                row[F_ICE0 : F_ICE0 + 4] = (f.onset_s, f.growth_s, f.eta, ICING_LOCATIONS.index(f.location))
            elif isinstance(f, CgShift):
                row[F_CG0 : F_CG0 + 4] = (f.onset_s, f.growth_s, f.dx_m, f.dy_m)
            elif isinstance(f, VerticalTailLoss):
                row[F_VT0 : F_VT0 + 2] = (f.onset_s, f.fraction)
            else:
                row[F_TIP0 : F_TIP0 + 3] = (f.onset_s, -1.0 if f.side == "left" else 1.0, f.span_fraction)
                row[F_TIP0 + 3 : F_TIP0 + 10] = tip_loss(f.span_fraction, params)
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


#: (lo, hi) of each drawn damage parameter, per damage type (``FailureSampler.damage_ranges``)
DAMAGE_RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "effectiveness_loss": {"effectiveness": (0.1, 0.7)},
    "icing": {"eta": (0.05, 0.2), "growth_s": (10.0, 60.0)},
    "cg_shift": {"dx_m": (-1.5, 1.0), "dy_m": (-0.5, 0.5), "growth_s": (0.0, 20.0)},
    "vertical_tail_loss": {"fraction": (0.1, 0.8)},
    "wing_tip_loss": {"span_fraction": (0.05, 0.35)},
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
    damage_ranges : per damage type, (lo, hi) of each parameter drawn uniformly
        (``DAMAGE_RANGES``); the surface of an effectiveness loss and the side of a wing tip
        loss are drawn uniformly. Every range must lie within what the spec allows.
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
    damage_ranges: Mapping[str, Mapping[str, tuple[float, float]]] = dataclasses.field(
        default_factory=lambda: {k: dict(v) for k, v in DAMAGE_RANGES.items()}
    )

    def __post_init__(self) -> None:
        if not self.types:
            raise FailureError("types is empty: allowed is at least one failure type (or 'none')")
        for t in self.types:
            if t not in FAILURE_TYPES and t not in FRONTIER_FAMILIES:
                allowed = [*FAILURE_TYPES, *FRONTIER_FAMILIES]
                raise FailureError(f"failure type {short_repr(t)} is unknown; allowed types and families: {allowed}")
        if self.probabilities is not None:
            pr = np.asarray(self.probabilities, dtype=float)
            if pr.shape != (len(self.types),) or np.any(pr < 0) or not np.isclose(pr.sum(), 1.0):
                raise FailureError(
                    f"probabilities {self.probabilities!r} must be {len(self.types)} non-negative numbers summing to 1"
                )
        lo, hi = self.onset_range_s
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
            raise FailureError(f"onset_range_s {short_repr(self.onset_range_s)}: allowed is finite 0 <= lo <= hi (s)")
        _check_time("engine_ramp_s", self.engine_ramp_s)
        if not 0.0 <= self.combined_probability <= 1.0:
            raise FailureError(f"combined_probability {self.combined_probability!r}: allowed is a number in [0, 1]")
        lo, hi = self.thrust_remaining_range
        if not 0 <= lo <= hi <= 1:
            raise FailureError(f"thrust_remaining_range {self.thrust_remaining_range!r}: allowed is 0 <= lo <= hi <= 1")
        for surf, (lo, hi) in self.jam_range_deg.items():
            if surf not in SURFACES or not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise FailureError(f"jam_range_deg[{surf!r}] = {(lo, hi)!r}: surfaces are {list(SURFACES)}, lo <= hi")
        for kind, ranges in self.damage_ranges.items():
            if kind not in _DAMAGE_CLASSES or set(ranges) != set(DAMAGE_RANGES[kind]):
                raise FailureError(
                    f"damage_ranges[{kind!r}] = {ranges!r}: allowed types {list(DAMAGE_RANGES)}, "
                    f"each with the keys of DAMAGE_RANGES"
                )
            for name, (lo, hi) in ranges.items():
                if not (is_real(lo) and is_real(hi) and lo <= hi):
                    raise FailureError(f"damage_ranges[{kind!r}][{name!r}] = {(lo, hi)!r}: allowed is lo <= hi")
                self._damage(kind, {name: lo}, None)  # both ends are valid specs, or this names the bad one
                self._damage(kind, {name: hi}, None)
        if self.probabilities is not None:  # Generator.choice's cumulative distribution, computed once
            cdf = np.asarray(self.probabilities, dtype=float).cumsum()
            cdf /= cdf[-1]
            object.__setattr__(self, "_cdf", cdf)

    def _draw_type(self, rng: np.random.Generator) -> str:
        """``types[rng.choice(len(types), p=probabilities)]``, drawing the same numbers without
        choice's per-call checks (a third of a reset's sampling; equality tested)."""
        if self.probabilities is None:
            return self.types[int(rng.integers(0, len(self.types)))]
        cdf = self._cdf  # type: ignore[attr-defined]  # set in __post_init__, not a field: no repr, eq or replace
        return self.types[int(cdf.searchsorted(rng.random(), side="right"))]

    def _damage(self, kind: str, given: Mapping[str, float], rng: np.random.Generator | None) -> dict[str, Any]:
        """A damage spec of ``kind``: its parameters drawn from ``damage_ranges`` in a fixed
        order (``given`` ones kept, for the range checks, which pass ``rng=None``)."""
        spec: dict[str, Any] = {"type": kind}
        if kind == "effectiveness_loss":
            spec["surface"] = SURFACES[int(rng.integers(0, 4))] if rng is not None else SURFACES[0]
        if kind == "wing_tip_loss":
            spec["side"] = WING_SIDES[int(rng.integers(0, 2))] if rng is not None else WING_SIDES[0]
        for name, (lo, hi) in self.damage_ranges.get(kind, DAMAGE_RANGES[kind]).items():
            spec[name] = float(given[name]) if name in given else float(rng.uniform(lo, hi)) if rng else float(lo)
        try:
            _one_from_spec(spec)
        except FailureError as exc:
            raise FailureError(f"damage_ranges[{kind!r}]: {exc}") from None
        return spec

    def sample(self, rng: np.random.Generator) -> dict[str, Any] | list[dict[str, Any]]:
        """One failure spec drawn from ``rng``: a dict, or with ``combined_probability`` a
        list of two (the draw for the second happens only when that probability is above 0,
        so other samplers keep their sequences)."""
        kind = self._draw_type(rng)
        onset = float(rng.uniform(*self.onset_range_s))
        if kind == "none":
            return {"type": "none"}
        if kind in FRONTIER_FAMILIES:
            return frontier_failure(kind, onset, rng, self.engine_ramp_s)
        if kind == "engine_out":
            first = {
                "type": "engine_out",
                "engine": int(rng.integers(1, 3)),
                "onset_s": onset,
                "ramp_s": self.engine_ramp_s,
                "thrust_remaining": float(rng.uniform(*self.thrust_remaining_range)),
            }
        elif kind in _DAMAGE_CLASSES:
            first = self._damage(kind, {}, rng) | {"onset_s": onset}
        else:
            lo, hi = self.jam_range_deg[kind[: -len("_jam")]]
            first = {"type": kind, "angle_deg": float(rng.uniform(lo, hi)), "onset_s": onset}
        if self.combined_probability > 0.0 and rng.uniform() < self.combined_probability:
            return [first, combined_second(first, rng, self.engine_ramp_s)]
        return first
