"""The task's settings: :class:`TaskConfig`, the keywords of ``gymnasium.make("FaultAircraft-v0",
...)``, of ``make_vec`` and of suite files' ``env_kwargs``, checked when made.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import timing
from .checks import UnknownSettingError, is_finite, is_real, short_repr
from .failures import (
    FailureError,
    FailureSampler,
    jam_travel,
)
from .params import AircraftParams, default_params, load_params
from .turbulence import INTENSITY_SIGMA_M_S


def _pair(name: str, v: Sequence[float], lo: float = -math.inf, hi: float = math.inf) -> tuple[float, float]:
    if isinstance(v, str) or not isinstance(v, Sequence | np.ndarray) or len(v) != 2 or not all(map(is_real, v)):
        raise ValueError(f"{name} = {v!r} must be a (low, high) pair of numbers")
    a, b = float(v[0]), float(v[1])
    if not (math.isfinite(a) and math.isfinite(b) and lo <= a <= b <= hi):
        raise ValueError(f"{name} = {v!r} must be (low, high) with {lo} <= low <= high <= {hi}")
    return a, b


def _check_jam_travel(sampler: FailureSampler, params: AircraftParams) -> None:
    for surf, (lo, hi) in sampler.jam_range_deg.items():
        if f"{surf}_jam" not in sampler.types:
            continue
        tlo, thi = (math.degrees(v) for v in jam_travel(params, surf))
        if not (tlo - 1e-9 <= lo and hi <= thi + 1e-9):
            raise ValueError(
                f"jam_range_deg[{surf!r}] = {(lo, hi)!r} deg reaches beyond the {surf}'s travel "
                f"[{tlo:.4g}, {thi:.4g}] deg; allowed is a range within it"
            )


def _check_envelope_start(config: TaskConfig, params: AircraftParams) -> None:
    """Every start the ranges can draw must lie inside the speed envelope (a trim may still
    fail at a corner, which reset reports; a range wholly outside is a config error)."""
    from .atmosphere import isa_kernel

    lo_v = config.mach_range[0] * isa_kernel(config.altitude_range_m[1])[3]
    hi_v = config.mach_range[1] * isa_kernel(config.altitude_range_m[0])[3]
    if not (params.V_min < lo_v and hi_v < params.V_max):
        raise ValueError(
            f"altitude_range_m = {config.altitude_range_m!r} with mach_range = {config.mach_range!r} gives "
            f"airspeeds {lo_v:.1f}-{hi_v:.1f} m/s, outside the envelope ({params.V_min:.0f}, {params.V_max:.0f}) m/s"
        )


#: settings that shape only what an episode draws when its options give no failure
#: (``failure``) or no start (``initial``); a suite's scenarios give both, so a difference in
#: them between training and a suite changes nothing the suite flies
DRAW_ONLY_KEYS = (
    "failure_types",
    "failure_probabilities",
    "onset_range_s",
    "thrust_remaining_range",
    "jam_range_deg",
    "combined_probability",
    "altitude_range_m",
    "mach_range",
    "heading_range_deg",
)


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """Everything that defines the task: the keywords of ``gymnasium.make("FaultAircraft-v0", ...)``,
    of ``make_vec`` and of suite files' ``env_kwargs``. Checked when made: a bad value is a
    ValueError naming the field and what is allowed (``from_kwargs`` also names unknown keys).

    Parameters
    ----------
    aircraft : str or None, default None
        Path of an aircraft data file (TOML, the schema of ``data/thesis_transport.toml``);
        None is the thesis transport. Changes what observations and actions mean.
    control_hz : float, default 20.0
        Decisions per second, Hz, in [1, 200].
    substep_s : float or None, default None
        RK4 step, s, in (0, 0.05]; must divide 1 / control_hz. None: the longest step of at
        most 0.05 s that does (``rk4_step_s``; one step per decision at 20 Hz). Each step
        sees the effectors where they are at its stage times and is split where a failure
        starts (``simulate.advance``), so 0.05 s is more accurate than 0.025 s was with
        effectors held over the step (``benchmarks/bench_substeps.py``).
    episode_s : float, default 60.0
        Episode length, s; the env truncates after ``episode_steps`` = episode_s x control_hz.
    ideal_actuators : bool, default False
        True: effectors reach their command at once (the thesis' runs); False: rate limits
        and first-order lags of the data file (surfaces 40 deg/s, 0.05 s; stabilizer 1 deg/s;
        engine spool 1.5 s).
    action_mode : {"trim_offset", "absolute"}, default "trim_offset"
        "trim_offset": command = pre-failure trim + a x (1, 1, 25 deg, 25 deg, 30 deg, 9 deg), so
        a = 0 holds the trim; "absolute": [-1, 1] maps onto each effector's travel.
    altitude_range_m : (float, float), default (3500, 4500)
        Start altitude drawn uniformly, m, within [100, 12000].
    mach_range : (float, float), default (0.45, 0.55)
        Start Mach number drawn uniformly, within [0.2, 0.8]; every start must lie inside the
        speed envelope.
    heading_range_deg : (float, float), default (0, 360)
        Start heading drawn uniformly, deg.
    failure_types : sequence of str, default ("engine_out", "rudder_jam", "elevator_jam")
        Failure types to draw from: "none", "engine_out", "elevator_jam", "aileron_jam",
        "rudder_jam", "stabilizer_jam", and the damage types "effectiveness_loss", "icing",
        "cg_shift", "vertical_tail_loss", "wing_tip_loss" (drawn within
        ``failures.DAMAGE_RANGES``). At least one.
    failure_probabilities : sequence of float or None, default None
        Probability of each of ``failure_types`` (summing to 1); None is uniform.
    onset_range_s : (float, float), default (5, 15)
        Failure onset drawn uniformly, s, finite, >= 0.
    engine_ramp_s : float, default 5.0
        Spool-down time of an engine loss, s (thesis: 5 s); 0 is a step.
    combined_probability : float, default 0.0
        Probability that a drawn failure comes with a second one at the same onset: an
        engine loss with a rudder jam within +-3 deg, or a surface jam with a full loss of
        either engine (as the hard suite draws them).
    thrust_remaining_range : (float, float), default (0, 0)
        Thrust left after an engine loss, fraction in [0, 1], drawn uniformly; 0 is a full
        loss (the engine windmills), above 0 a partial one (it keeps running, no windmilling).
    jam_range_deg : mapping of surface to (float, float) or None, default None
        Jam angle ranges, deg, per surface ("elevator", "aileron", "rudder", "stabilizer"),
        within the surface's travel; None keeps the defaults (rudder -8..8, elevator -2..10,
        aileron -5..5, stabilizer -3..1).
    detection : {"delayed", "instant", "none"}, default "delayed"
        When the observation's fault-detection flags rise: ``detection_delay_s`` after onset,
        at onset, or never.
    detection_delay_s : float, default 0.5
        Detection delay, s, >= 0.
    damage_detection : {"none", "generic"}, default "none"
        Damage (the five damage types) raises no detection flag: the controller is not told.
        "generic" adds ``info["damage_detected"]``, True from ``detection_delay_s`` after the
        first damage's onset: that something changed, never what.
    model_uncertainty : float, default 0.0
        Relative scatter (1 sigma, clipped at 2 sigma), in [0, 0.3], drawn per episode on the
        aircraft's aerodynamic coefficients and derivatives, mass and inertia
        (``AircraftParams.perturbed``). The episode starts trimmed on the drawn aircraft;
        controllers keep the nominal model (``FaultTask.params``). 0 is the data file's aircraft.
    turbulence : {None, "light", "moderate", "severe"} or a sequence of them, default None
        Dryden turbulence (MIL-F-8785C intensities 1.5, 3 and 6 m/s); a sequence draws the
        level of each episode uniformly from it.
    wind_ned_m_s : (float, float, float), default (0, 0, 0)
        Constant wind, north-east-down, m/s, each component in [-100, 100].
    sensor_noise : float, default 0.0
        Standard deviation of white noise on observation entries 0-21, in scaled units, in [0, 10].
    sensor_bias : float, default 0.0
        Standard deviation of a per-episode bias on the same entries, scaled units, in [0, 10].
    w_altitude, w_airspeed, w_heading, w_bank, w_sideslip, w_smoothness : float
        Reward weights, default 0.3, 0.2, 0.2, 0.1, 0.1, 0.1; non-negative, summing to at most 1.
    altitude_scale_m, airspeed_scale_m_s, heading_scale_deg, bank_scale_deg, sideslip_scale_deg : float
        Error at which each reward term saturates, default 50 m, 5 m/s, 10 deg, 10 deg, 2 deg.
    smoothness_scale : float, default 0.05
        Mean absolute action change per step at which the smoothness term saturates.
    crash_penalty : float or None, default None
        Reward of a terminating step, negated; None is the episode length in steps, so a
        crash's return is below that of any flight that stays up.
    max_altitude_loss_m : float or None, default 1000.0
        Terminate ("altitude_loss") this far below the reference altitude, m; None disables it.
    envelope_limits : bool, default True
        False keeps only ground impact, altitude loss and blow-ups as terminations (the
        thesis' runs fly to the ground).
    """

    aircraft: str | None = None
    control_hz: float = timing.CONTROL_HZ
    substep_s: float | None = None
    episode_s: float = timing.EPISODE_S
    ideal_actuators: bool = False
    action_mode: str = "trim_offset"
    altitude_range_m: tuple[float, float] = (3500.0, 4500.0)
    mach_range: tuple[float, float] = (0.45, 0.55)
    heading_range_deg: tuple[float, float] = (0.0, 360.0)
    failure_types: tuple[str, ...] = ("engine_out", "rudder_jam", "elevator_jam")
    failure_probabilities: tuple[float, ...] | None = None
    onset_range_s: tuple[float, float] = (5.0, 15.0)
    engine_ramp_s: float = 5.0
    thrust_remaining_range: tuple[float, float] = (0.0, 0.0)
    combined_probability: float = 0.0
    jam_range_deg: Mapping[str, tuple[float, float]] | None = None
    detection: str = "delayed"
    detection_delay_s: float = 0.5
    damage_detection: str = "none"
    model_uncertainty: float = 0.0
    turbulence: str | tuple[str, ...] | None = None
    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sensor_noise: float = 0.0
    sensor_bias: float = 0.0
    w_altitude: float = 0.3
    w_airspeed: float = 0.2
    w_heading: float = 0.2
    w_bank: float = 0.1
    w_sideslip: float = 0.1
    w_smoothness: float = 0.1
    altitude_scale_m: float = 50.0
    airspeed_scale_m_s: float = 5.0
    heading_scale_deg: float = 10.0
    bank_scale_deg: float = 10.0
    sideslip_scale_deg: float = 2.0
    smoothness_scale: float = 0.05
    crash_penalty: float | None = None
    max_altitude_loss_m: float | None = 1000.0
    envelope_limits: bool = True

    @classmethod
    def from_kwargs(cls, kwargs: Mapping[str, Any]) -> TaskConfig:
        """The config from user keywords (``gym.make`` or a suite's ``env_kwargs``); an unknown
        key or a bad value is a ValueError that names it and says what is allowed."""
        if not isinstance(kwargs, Mapping):
            raise ValueError(f"env settings must be a mapping of keyword to value, got {type(kwargs).__name__}")
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(str(k) for k in kwargs if k not in names)
        if unknown:
            # Python's own words first ("unexpected keyword argument 'x'"): clients such as torchrl
            # recognise a keyword the env does not take by them, and retry without it
            raise UnknownSettingError(
                f"got an unexpected keyword argument {unknown[0]!r}: unknown env setting(s) {unknown}; "
                f"allowed: {', '.join(names)}"
            )
        return cls(**kwargs)

    def __post_init__(self) -> None:
        self._check_types()
        self._check_timing()
        self._check_modes()
        self._check_draws()
        self._check_reward_and_limits()
        try:
            sampler = self.sampler()  # failure types, probabilities and ranges
        except FailureError as exc:
            raise ValueError(str(exc)) from None
        params = self.load_params()  # a bad aircraft file fails here, not at the first reset
        _check_jam_travel(sampler, params)
        _check_envelope_start(self, params)

    def _check_types(self) -> None:
        """Each field of the type it must have (a number, a boolean, a path)."""
        for name in _BOOL_FIELDS:
            v = getattr(self, name)
            if not isinstance(v, bool | np.bool_):
                raise ValueError(f"{name} = {v!r} must be a boolean (True or False)")
        for name in _NUMBER_FIELDS + _OPTIONAL_NUMBER_FIELDS:
            v = getattr(self, name)
            if v is None and name in _OPTIONAL_NUMBER_FIELDS:
                continue
            if not is_real(v):
                allowed = "a number or None" if name in _OPTIONAL_NUMBER_FIELDS else "a number"
                raise ValueError(f"{name} = {short_repr(v)} must be {allowed}, got {type(v).__name__}")
            try:
                float(v)
            except OverflowError:  # an integer beyond any float: no physical setting is that large
                raise ValueError(f"{name} = {short_repr(v)} is too large to be a number of this setting") from None
        if self.aircraft is not None and not isinstance(self.aircraft, str | Path):
            raise ValueError(f"aircraft = {self.aircraft!r} must be a path or None")

    def _check_timing(self) -> None:
        """The control rate, the integration step and the episode's length."""
        if not (math.isfinite(self.control_hz) and 1.0 <= self.control_hz <= 200.0):
            raise ValueError(f"control_hz = {self.control_hz!r} must be in [1, 200] Hz")
        if self.substep_s is None:
            pass  # the longest step up to MAX_SUBSTEP_S that divides the control step
        elif not (math.isfinite(self.substep_s) and 0 < self.substep_s <= MAX_SUBSTEP_S):
            raise ValueError(f"substep_s = {self.substep_s!r} must be in (0, 0.05] s and divide 1/control_hz")
        elif abs(self.n_substeps * self.substep_s - 1.0 / self.control_hz) > 1e-9:
            raise ValueError(
                f"substep_s = {self.substep_s!r} must divide the control step 1/{self.control_hz} s "
                "and be at most 0.05 s"
            )
        if not (math.isfinite(self.episode_s) and 0 < self.episode_s <= MAX_EPISODE_S):
            raise ValueError(f"episode_s = {self.episode_s!r} must be a number of seconds in (0, {MAX_EPISODE_S:g}]")
        if self.episode_steps < 1:
            raise ValueError(
                f"episode_s = {self.episode_s!r} at control_hz = {self.control_hz!r} gives "
                f"{self.episode_s * self.control_hz:.3g} decision steps; an episode needs at least one"
            )

    def _check_modes(self) -> None:
        """The action, detection and model-uncertainty settings."""
        if self.action_mode not in ("trim_offset", "absolute"):
            raise ValueError(f"action_mode = {self.action_mode!r}: allowed 'trim_offset' or 'absolute'")
        if self.detection not in ("none", "delayed", "instant"):
            raise ValueError(f"detection = {self.detection!r}: allowed 'none', 'delayed' or 'instant'")
        if not (math.isfinite(self.detection_delay_s) and self.detection_delay_s >= 0):
            raise ValueError(f"detection_delay_s = {self.detection_delay_s!r} must be >= 0")
        if self.damage_detection not in ("none", "generic"):
            raise ValueError(f"damage_detection = {self.damage_detection!r}: allowed 'none' or 'generic'")
        if not (math.isfinite(self.model_uncertainty) and 0.0 <= self.model_uncertainty <= MAX_MODEL_UNCERTAINTY):
            raise ValueError(
                f"model_uncertainty = {self.model_uncertainty!r} must be a relative scatter in "
                f"[0, {MAX_MODEL_UNCERTAINTY}]"
            )

    def _check_draws(self) -> None:
        """What episodes are drawn from: the start's ranges, the failures, the turbulence."""
        _pair("altitude_range_m", self.altitude_range_m, 100.0, 12000.0)
        _pair("mach_range", self.mach_range, 0.2, 0.8)
        _pair("heading_range_deg", self.heading_range_deg, -360.0, 720.0)
        _pair("onset_range_s", self.onset_range_s, 0.0, 1e6)
        _pair("thrust_remaining_range", self.thrust_remaining_range, 0.0, 1.0)
        if not (math.isfinite(self.engine_ramp_s) and self.engine_ramp_s >= 0):
            raise ValueError(f"engine_ramp_s = {self.engine_ramp_s!r} must be a finite number of seconds >= 0")
        if isinstance(self.failure_types, str) or not isinstance(self.failure_types, Sequence):
            raise ValueError(f"failure_types = {self.failure_types!r} must be a list of failure types")
        if self.failure_probabilities is not None and (
            isinstance(self.failure_probabilities, str)
            or not isinstance(self.failure_probabilities, Sequence | np.ndarray)
            or not all(is_finite(p) for p in self.failure_probabilities)
        ):
            raise ValueError(
                f"failure_probabilities = {self.failure_probabilities!r} must be None or a list of numbers, "
                "one per failure type, summing to 1"
            )
        if len(self.failure_types) == 0:
            raise ValueError(
                "failure_types = () is empty: give at least one type, or ('none',) for flights without failures"
            )
        levels = self.turbulence_levels
        if levels is not None and (
            not levels or any(not isinstance(v, str) or v not in INTENSITY_SIGMA_M_S for v in levels)
        ):
            raise ValueError(
                f"turbulence = {self.turbulence!r}: allowed None, 'light', 'moderate', 'severe', or a list of them"
            )
        if not (is_real(self.combined_probability) and 0.0 <= self.combined_probability <= 1.0):
            raise ValueError(f"combined_probability = {self.combined_probability!r} must be a number in [0, 1]")

    def _check_reward_and_limits(self) -> None:
        """The reward's weights and scales, the sensors, the crash cost, the limits and the wind."""
        for name in _NONNEGATIVE_FIELDS:
            v = getattr(self, name)
            if not (is_finite(v) and v >= 0):
                raise ValueError(f"{name} = {short_repr(v)} must be a non-negative number")
        for name in ("sensor_noise", "sensor_bias"):
            if getattr(self, name) > MAX_SENSOR_STD:
                raise ValueError(
                    f"{name} = {short_repr(getattr(self, name))}: allowed is a standard deviation in [0, "
                    f"{MAX_SENSOR_STD:g}] scaled units (observations are clipped at +-{MAX_SENSOR_STD:g})"
                )
        wsum = self.w_altitude + self.w_airspeed + self.w_heading + self.w_bank + self.w_sideslip + self.w_smoothness
        if wsum > 1.0 + 1e-9:
            raise ValueError(
                f"reward weights sum to {wsum:.4g}; they must sum to at most 1 so the step reward stays in [0, 1]"
            )
        for name in _SCALE_FIELDS:
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} = {v!r} must be positive")
        if self.crash_penalty is not None and not (math.isfinite(self.crash_penalty) and self.crash_penalty >= 0):
            raise ValueError(f"crash_penalty = {self.crash_penalty!r} must be a non-negative number or None")
        if self.max_altitude_loss_m is not None and not (
            math.isfinite(self.max_altitude_loss_m) and self.max_altitude_loss_m > 0
        ):
            raise ValueError(f"max_altitude_loss_m = {self.max_altitude_loss_m!r} must be positive or None")
        if (
            isinstance(self.wind_ned_m_s, str)
            or not isinstance(self.wind_ned_m_s, Sequence)
            or len(self.wind_ned_m_s) != 3
            or not all(is_finite(w) and abs(w) <= MAX_WIND_M_S for w in self.wind_ned_m_s)
        ):
            raise ValueError(
                f"wind_ned_m_s = {short_repr(self.wind_ned_m_s, 80)} must be three numbers in "
                f"[{-MAX_WIND_M_S:g}, {MAX_WIND_M_S:g}] m/s"
            )
        if self.jam_range_deg is not None:
            if not isinstance(self.jam_range_deg, Mapping):
                raise ValueError(f"jam_range_deg = {self.jam_range_deg!r} must map a surface to a (low, high) pair")
            for surf, rng in self.jam_range_deg.items():
                _pair(f"jam_range_deg[{surf!r}]", rng)

    @property
    def turbulence_levels(self) -> tuple[str, ...] | None:
        """The turbulence levels episodes draw from (one for a fixed level), or None."""
        t = self.turbulence
        if t is None:
            return None
        if isinstance(t, str):
            return (t,)
        return tuple(t) if isinstance(t, list | tuple) else (t,)

    @property
    def n_substeps(self) -> int:
        if self.substep_s is None:
            return max(1, math.ceil(1.0 / (self.control_hz * MAX_SUBSTEP_S) - 1e-9))
        return max(1, round(1.0 / (self.control_hz * self.substep_s)))

    @property
    def rk4_step_s(self) -> float:
        """The RK4 step the env integrates with, s (``substep_s``, or the one None gives)."""
        return 1.0 / (self.control_hz * self.n_substeps)

    @property
    def dt(self) -> float:
        return 1.0 / self.control_hz

    @property
    def episode_steps(self) -> int:
        return round(self.episode_s * self.control_hz)

    @property
    def penalty(self) -> float:
        """Crash penalty; by default the episode length in steps, so that a crash's return
        (at most steps flown - penalty < 0) is below that of any flight that stays up (>= 0)."""
        return float(self.episode_steps) if self.crash_penalty is None else float(self.crash_penalty)

    def sampler(self) -> FailureSampler:
        kw: dict[str, Any] = {}
        if self.jam_range_deg is not None:
            kw["jam_range_deg"] = dict(FailureSampler().jam_range_deg) | {
                k: tuple(v) for k, v in self.jam_range_deg.items()
            }
        return FailureSampler(
            types=tuple(self.failure_types),
            probabilities=None if self.failure_probabilities is None else tuple(self.failure_probabilities),
            onset_range_s=(self.onset_range_s[0], self.onset_range_s[1]),
            engine_ramp_s=self.engine_ramp_s,
            thrust_remaining_range=(self.thrust_remaining_range[0], self.thrust_remaining_range[1]),
            combined_probability=float(self.combined_probability),
            **kw,
        )

    def load_params(self) -> AircraftParams:
        return default_params() if self.aircraft is None else load_params(Path(self.aircraft))


_BOOL_FIELDS = ("ideal_actuators", "envelope_limits")
_NONNEGATIVE_FIELDS = (
    "sensor_noise",
    "sensor_bias",
    "w_altitude",
    "w_airspeed",
    "w_heading",
    "w_bank",
    "w_sideslip",
    "w_smoothness",
)
_SCALE_FIELDS = (  # positive: the error at which a reward term saturates
    "altitude_scale_m",
    "airspeed_scale_m_s",
    "heading_scale_deg",
    "bank_scale_deg",
    "sideslip_scale_deg",
    "smoothness_scale",
)
_NUMBER_FIELDS = (
    "control_hz",
    "episode_s",
    "engine_ramp_s",
    "detection_delay_s",
    "model_uncertainty",
    *_NONNEGATIVE_FIELDS,
    *_SCALE_FIELDS,
)
_OPTIONAL_NUMBER_FIELDS = ("substep_s", "crash_penalty", "max_altitude_loss_m")
MAX_SUBSTEP_S = 0.05
MAX_EPISODE_S = 3600.0  # an hour: a longer episode's histories no longer fit the evaluator's memory
MAX_MODEL_UNCERTAINTY = 0.3  # beyond it, clipped 2-sigma draws could flip a derivative's sign
# observations are scaled to order 1 and clipped at task_layout.OBS_CLIP = 10: noise or bias
# wider than that whole range is no longer a sensor's
MAX_SENSOR_STD = 10.0
# a constant wind's component: the strongest jet-stream cores reach about 100 m/s
MAX_WIND_M_S = 100.0
