"""The fault-recovery task for a batch of aircraft: the engine under both envs.

:class:`FaultTask` holds N aircraft (one for ``FaultAircraftEnv``, N for the batched
env). Each decision step runs one compiled kernel per aircraft: map the action to
commands, move the actuators, integrate RK4 substeps, then build the observation,
reward and termination; turbulence and sensor noise are drawn inside it from each
aircraft's counter-based generator (``fault_aircraft_env.rng``). Resets (trim, scenario
draw, recoverability, the episode's generator key) run in Python per aircraft with that
aircraft's own numpy generator, so a batch equals N single envs.
The task's array layout is in ``task_layout``, its settings (``TaskConfig``) in
``task_config`` and its compiled step in ``task_kernels``; their public names are importable
from here. This module knows nothing about Gymnasium, baselines or SB3.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .checks import is_finite, short_repr
from .damage import damaged_params
from .dynamics import derivatives
from .failures import (
    F_HAS_DAMAGE,
    FailureError,
    compile_failures,
    failures_to_spec,
    parse_failures,
)
from .params import AircraftParams, ParamsError
from .simulate import PARALLEL_MIN_BATCH, actuator_table
from .state import X, Y
from .task_config import MAX_EPISODE_S, MAX_MODEL_UNCERTAINTY, MAX_SUBSTEP_S, TaskConfig
from .task_kernels import Batch, _batch_parallel, _batch_serial, _observe
from .task_layout import (
    _C_ABS,
    _C_ALPHA_MAX,
    _C_ALPHA_MIN,
    _C_ALTLOSS,
    _C_DT,
    _C_NOISE,
    _C_NZMAX,
    _C_NZMIN,
    _C_PEN,
    _C_PHIMAX,
    _C_S,
    _C_THMAX,
    _C_TURB,
    _C_VMAX,
    _C_VMIN,
    _C_W,
    _C_WIND,
    _N_CFG,
    _TERMINATION_OBJ,
    ACTION_AUTHORITY,
    N_OBS,
    O_AIRSPEED,
    O_ALPHA,
    O_ALT,
    O_BETA,
    O_FDI,
    O_H_ERR,
    O_HDOT,
    O_INT,
    O_P,
    O_PHI,
    O_POS,
    O_PSI_ERR,
    O_Q,
    O_R,
    O_THETA,
    O_V_ERR,
    OBS_CLIP,
    OBS_LABELS,
    OBS_OFFSET,
    OBS_SCALE,
    REWARD_TERMS,
    STATE_ARRAYS,
    TERMINATION_REASONS,
)
from .trim import FlightCondition, Recovery, TrimError, TrimResult, recovery_after, recovery_budget, trim_normal
from .turbulence import N_GUST_PARAMS, DrydenTurbulence

# the layout's and the config's public names are this module's too (the envs, the baselines and
# user code import them from here)
__all__ = [
    "ACTION_AUTHORITY",
    "INFO_KEYS",
    "MAX_EPISODE_S",
    "MAX_MODEL_UNCERTAINTY",
    "MAX_START_ALPHA_DEG",
    "MAX_SUBSTEP_S",
    "N_OBS",
    "OBS_CLIP",
    "OBS_LABELS",
    "OBS_OFFSET",
    "OBS_SCALE",
    "OPTIONAL_INFO_KEYS",
    "O_AIRSPEED",
    "O_ALPHA",
    "O_ALT",
    "O_BETA",
    "O_FDI",
    "O_HDOT",
    "O_H_ERR",
    "O_INT",
    "O_P",
    "O_PHI",
    "O_POS",
    "O_PSI_ERR",
    "O_Q",
    "O_R",
    "O_THETA",
    "O_V_ERR",
    "REWARD_TERMS",
    "STATE_ARRAYS",
    "TERMINATION_REASONS",
    "FaultTask",
    "TaskConfig",
    "check_reset_options",
]


# what options["initial"] may give, and the range of each
_INITIAL_RANGES = (("altitude_m", 100.0, 12000.0), ("mach", 0.2, 0.8), ("heading_deg", -360.0, 720.0))
_INITIAL_KEYS = {key for key, _, _ in _INITIAL_RANGES}
_RANGE = {key: (lo, hi) for key, lo, hi in _INITIAL_RANGES}
MAX_START_ALPHA_DEG = 10.0  # drawn starts keep this margin to the stall (as the suites' do)
_START_DRAWS = 100
_OPTION_KEYS = {"failure", "initial"}


class FaultTask:
    """N aircraft flying the fault-recovery task (see module docstring). Its per-aircraft
    arrays (``X``, ``OBS``, ``R``, ...; first axis the aircraft) are those of
    :data:`~fault_aircraft_env.task_layout.STATE_ARRAYS`."""

    if TYPE_CHECKING:  # the arrays are made from STATE_ARRAYS in __init__, which a type checker cannot follow

        def __getattr__(self, name: str) -> np.ndarray: ...

    def __init__(self, config: TaskConfig, n: int):
        self.config = config
        self.n = n
        self.params = config.load_params()
        self._table = actuator_table(self.params)
        self._sampler = config.sampler()
        self._nominal = trim_normal(self.params)
        c = config
        cfg = np.zeros(_N_CFG)
        cfg[_C_W : _C_W + 6] = (c.w_altitude, c.w_airspeed, c.w_heading, c.w_bank, c.w_sideslip, c.w_smoothness)
        cfg[_C_S : _C_S + 6] = (
            c.altitude_scale_m,
            c.airspeed_scale_m_s,
            math.radians(c.heading_scale_deg),
            math.radians(c.bank_scale_deg),
            math.radians(c.sideslip_scale_deg),
            c.smoothness_scale,
        )
        cfg[_C_PEN] = c.penalty
        cfg[_C_ALTLOSS] = math.inf if c.max_altitude_loss_m is None else c.max_altitude_loss_m
        cfg[_C_ABS] = 1.0 if c.action_mode == "absolute" else 0.0
        cfg[_C_DT] = c.dt
        pr = self.params
        cfg[_C_ALPHA_MAX], cfg[_C_ALPHA_MIN] = pr.alpha_stall, pr.alpha_min
        cfg[_C_VMAX], cfg[_C_VMIN] = pr.V_max, pr.V_min
        cfg[_C_NZMAX], cfg[_C_NZMIN] = pr.nz_max, pr.nz_min
        cfg[_C_PHIMAX], cfg[_C_THMAX] = pr.phi_max, pr.theta_max
        cfg[_C_NOISE] = c.sensor_noise
        cfg[_C_TURB] = 0.0 if c.turbulence_levels is None else 1.0
        cfg[_C_WIND : _C_WIND + 3] = c.wind_ned_m_s
        if not c.envelope_limits:  # only ground impact, altitude loss and blow-ups end an episode
            cfg[_C_ALPHA_MAX] = cfg[_C_VMAX] = cfg[_C_NZMAX] = cfg[_C_PHIMAX] = cfg[_C_THMAX] = math.inf
            cfg[_C_ALPHA_MIN] = cfg[_C_VMIN] = cfg[_C_NZMIN] = -math.inf
        self._cfg = cfg
        self._auth = ACTION_AUTHORITY.copy()
        for spec in STATE_ARRAYS:  # every per-aircraft array, as task_layout.STATE_ARRAYS lists it
            setattr(self, spec.name, np.full((n, *spec.shape), spec.fill, dtype=spec.dtype))
        self.PAR[:] = self.params.packed()  # writeable, as the kernels' one array type
        self._kernel_call: Any = None  # the bound kernel: built on first use (and again after unpickling)
        self.trims: list[TrimResult | None] = [None] * n
        # the aircraft each flies: the nominal one (``params``, what controllers know) unless
        # ``model_uncertainty`` draws another per episode
        self.aircraft: list[AircraftParams] = [self.params] * n
        self.failures: list[tuple] = [()] * n
        self.failure_specs: list[list[dict]] = [[] for _ in range(n)]
        # the steady flight found after each episode's failure, or why none exists: the labels
        # a suite records are these, judged on the aircraft flown (suites.recoverable)
        self.recoveries: list[Recovery | None] = [None] * n
        # the per-episode facts the infos hand out (ONSET, recoverable) are kept up to date by
        # reset_one, so that a step's info costs no Python loop over the aircraft
        self._spec_obj = _object_array(self.failure_specs)
        self._reason_obj = _object_array([""] * n)
        self._wind_mean = np.asarray(config.wind_ned_m_s, dtype=float)
        self._turb = None  # one set of filters per level; aircraft i flies level TURB_LEVEL[i]
        self._gust_params = np.zeros((1, N_GUST_PARAMS))
        levels = config.turbulence_levels
        if levels is not None:
            V = self._nominal.condition.airspeed
            self._turb = [DrydenTurbulence(level, config.dt, V) for level in levels]
            self._gust_params = np.array([t.packed() for t in self._turb])
        self._noisy = config.sensor_noise > 0.0

    # -- reset ----------------------------------------------------------------------------
    _ARRAYS = tuple(spec.name for spec in STATE_ARRAYS if spec.restored)
    _LISTS = ("trims", "failures", "failure_specs", "recoveries", "aircraft")

    def reset_many(
        self,
        items: Sequence[tuple[int, np.random.Generator, Mapping[str, Any] | None]],
        restore_rngs: Sequence[np.random.Generator] = (),
    ) -> None:
        """Reset aircraft ``i`` with generator ``rng`` and ``options`` for each item, all or
        none: if one reset fails, every aircraft of ``items`` and the state of every generator
        (those of ``items`` and ``restore_rngs``) are put back as they were, then the error
        is raised. So a bad reset leaves the env exactly as it was."""
        idx = np.array([i for i, _, _ in items], dtype=np.intp)
        arrays = {k: getattr(self, k)[idx] for k in self._ARRAYS}  # fancy indexing copies
        lists = {k: [getattr(self, k)[i] for i in idx] for k in self._LISTS}
        gens = {id(g): g for g in [*(r for _, r, _ in items), *restore_rngs]}
        states = {k: g.bit_generator.state for k, g in gens.items()}
        try:
            for i, rng, options in items:
                self.reset_one(i, rng, options)
        except BaseException:
            for k, v in arrays.items():
                getattr(self, k)[idx] = v
            for k, v in lists.items():
                for i, item in zip(idx, v, strict=True):
                    getattr(self, k)[i] = item
            for i in idx:
                self._spec_obj[i] = self.failure_specs[i]
                self._reason_obj[i] = self._reason(i)
            for gid, g in gens.items():
                g.bit_generator.state = states[gid]
            raise

    def reset_one(self, i: int, rng: np.random.Generator, options: Mapping[str, Any] | None = None) -> None:
        """Trimmed cruise for aircraft i with a drawn (or given) initial condition and failure.
        Every check that can fail runs before aircraft i is touched; :meth:`reset_many` also
        puts its generator back. The generator's draws come in one fixed order: the start and
        aircraft, the failure, the turbulence level, then the sensors' bias, the gusts' state,
        the noise and the episode's key."""
        options, init = _checked_options(options)
        aircraft, h, mach, hdg, start_trim, level, failures, fault = self._draw_episode(rng, options, init)
        cond, tr, h = self._start_trim(aircraft, init, h, mach, hdg, start_trim)
        self._place_flight(i, tr, aircraft, fault, level, failures, cond, h)
        self._place_sensors_and_labels(i, rng, aircraft, failures, cond, tr, h)

    def _draw_episode(self, rng: np.random.Generator, options: Mapping[str, Any], init: Mapping[str, Any]):
        """The episode's aircraft, start, turbulence level and failure, drawn; nothing is touched."""
        c = self.config
        perturbed = c.model_uncertainty > 0
        # a perturbed aircraft whose damage would leave no physical aircraft (inertia not
        # positive definite, say) is drawn again, with its start and failure, from the
        # generator's next state; the draws of every other episode stay as they were
        for _ in range(_START_DRAWS):
            aircraft, h, mach, hdg, start_trim = self._draw_start(rng, init)
            drawn = self._sampler.sample(rng)
            levels = c.turbulence_levels
            level = int(rng.integers(len(levels))) if levels is not None and len(levels) > 1 else 0
            spec = options["failure"] if "failure" in options else drawn
            failures = parse_failures(spec)
            fault = compile_failures(failures, aircraft)
            problem = _unphysical(aircraft, failures, fault)
            if problem is None:
                break
            if not perturbed:
                raise ValueError(f"failure {failures_to_spec(failures)} leaves no physical aircraft: {problem}")
        else:
            raise ValueError(
                f"no aircraft drawn with model_uncertainty = {c.model_uncertainty} stays physical with failure "
                f"{failures_to_spec(failures)} ({_START_DRAWS} draws; the last: {problem})"
            )
        return aircraft, h, mach, hdg, start_trim, level, failures, fault

    def _start_trim(self, aircraft, init: Mapping[str, Any], h: float, mach: float, hdg: float, start_trim):
        """The start's condition (a given start over the drawn one) and its cruise trim, checked."""
        h = _number(init, "altitude_m", h)
        mach = _number(init, "mach", mach)
        hdg = _number(init, "heading_deg", hdg)
        cond = FlightCondition(altitude_m=h, mach=mach, psi=math.radians(hdg))
        if not self.params.V_min < cond.airspeed < self.params.V_max:
            raise ValueError(
                f"initial condition h = {h:.0f} m, Mach {mach:.3f} gives V = {cond.airspeed:.1f} m/s, "
                f"outside the envelope ({self.params.V_min:.0f}, {self.params.V_max:.0f}) m/s"
            )
        try:
            tr = start_trim or trim_normal(aircraft, cond, initial=self._nominal.values)
        except TrimError as exc:
            raise ValueError(f"no cruise trim at h = {h:.0f} m, Mach {mach:.3f}: {exc}") from exc
        if start_trim is not None:  # trimmed at psi = 0 while drawing; heading does not change a trim
            tr = dataclasses.replace(tr, x=tr.x.copy(), condition=cond)
            tr.x[X.psi] = cond.psi
        return cond, tr, h

    def _place_flight(self, i: int, tr: TrimResult, aircraft, fault, level: int, failures, cond, h: float) -> None:
        """Aircraft i's flight state at the trim, its failures and what detects them."""
        c = self.config
        self.trims[i] = tr
        self.aircraft[i] = aircraft
        self.PAR[i] = aircraft.packed()
        self.FAULT[i] = fault
        self.TURB_LEVEL[i] = level
        self.failures[i] = failures
        self.failure_specs[i] = failures_to_spec(failures)
        self.X[i] = tr.x
        self.ACT[i] = tr.u
        self.A_TRIM[i] = tr.u
        self.JAM[i] = np.nan
        self.T[i] = 0.0
        self.STEP[i] = 0
        self.CODE[i] = 0  # the last episode's end is not this one's
        self.R[i] = 0.0
        self.TERMS[i] = 0.0
        _, y = derivatives(tr.x, tr.u, aircraft, with_outputs=True)
        self.Y[i] = y
        self.REF[i] = (h, y[Y.V], cond.psi)
        self.INTEG[i] = 0.0
        self.PREV[i] = (
            0.0
            if c.action_mode == "trim_offset"
            else (2.0 * (tr.u - self._table[:, 0]) / (self._table[:, 1] - self._table[:, 0]) - 1.0)
        )
        self.DETECT[i] = np.inf
        self.DAMAGE_DETECT[i] = np.inf
        delay = c.detection_delay_s if c.detection == "delayed" else 0.0
        for f in failures:
            if f.detected_channel is None:  # damage: at most the generic flag, never what it is
                if c.damage_detection == "generic":
                    self.DAMAGE_DETECT[i] = min(self.DAMAGE_DETECT[i], f.onset_s + delay)
            elif c.detection != "none":
                self.DETECT[i, f.detected_channel] = f.onset_s + delay

    def _place_sensors_and_labels(
        self, i: int, rng: np.random.Generator, aircraft, failures, cond, tr, h: float
    ) -> None:
        """Aircraft i's sensor bias and noise, gust state, wind, recovery labels and first observation."""
        c = self.config
        self.BIAS[i] = rng.normal(0.0, c.sensor_bias, N_OBS) if c.sensor_bias > 0 else 0.0
        self.BIAS[i, O_FDI:] = 0.0
        self.NOISE[i] = 0.0
        if self._turb is not None:
            self.GUST[i] = self._turb[self.TURB_LEVEL[i]].stationary(rng)
        self.WIND[i] = self._wind_mean
        self.ONSET[i] = min((f.onset_s for f in failures), default=math.inf)
        budget = recovery_budget(c.episode_s, self.ONSET[i], h, c.max_altitude_loss_m)
        rec = recovery_after(aircraft, cond, failures, tr, *budget)
        self.recoverable[i], self.trimmable_at_condition[i] = rec.recoverable, rec.trimmable_at_condition
        self.recoveries[i] = rec
        self._spec_obj[i] = self.failure_specs[i]
        self._reason_obj[i] = rec.reason
        if self._noisy:
            self.NOISE[i, :O_FDI] = rng.normal(0.0, c.sensor_noise, O_FDI)
        if self._turb is not None or self._noisy:  # the key of the episode's turbulence and noise
            # (drawn only then: a clean env's generator draws what it drew before the key existed)
            self.KEY[i] = rng.integers(0, 2**64, size=2, dtype=np.uint64, endpoint=False)
        _observe(
            self.X[i],
            self.Y[i],
            self.ACT[i],
            0.0,
            self.REF[i],
            self.INTEG[i],
            self.DETECT[i],
            self._table,
            self.NOISE[i],
            self.BIAS[i],
            self.OBS[i],
            np.empty(N_OBS),
        )

    def scenario(self, i: int) -> dict[str, Any]:
        """Reset options that pose aircraft i's episode again: its failure and its start. What
        else the episode drew (the aircraft of ``model_uncertainty``, turbulence, sensor noise)
        is drawn anew; in calm air on the nominal aircraft the episode is the same."""
        trim = self.trims[i]
        if trim is None:
            raise ValueError(f"aircraft {i} has not been reset: it has no episode to pose again")
        cond = trim.condition
        return {
            "failure": copy.deepcopy(self.failure_specs[i]) or {"type": "none"},
            "initial": {"altitude_m": cond.altitude_m, "mach": cond.mach, "heading_deg": math.degrees(cond.psi)},
        }

    # -- state copies -----------------------------------------------------------------------
    def copy_from(self, source: FaultTask, i: int, rows: Sequence[int] | np.ndarray | slice | None = None) -> None:
        """Put aircraft ``i`` of ``source`` (a task with the same config) in ``rows`` of this
        one (all rows by default), with everything its flight depends on: the flight state,
        actuators and latched jams, its failures and damage, the aircraft flown, its
        references, integrals, the turbulence filters and the episode's generator key and
        counter (so the copies meet the same gusts and sensor noise). Each copy then flies bit
        for bit as the original does under the same actions: what a planner needs to roll the
        true aircraft forward."""
        if source.config != self.config:
            raise ValueError("copy_from needs a source task with the same config (its limits, reward and disturbances)")
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < source.n:
            raise ValueError(f"aircraft {i!r}: allowed is an integer in [0, {source.n})")
        idx = np.arange(self.n)[np.s_[:] if rows is None else rows]
        for spec in STATE_ARRAYS:
            getattr(self, spec.name)[idx] = getattr(source, spec.name)[i]
        for name in self._LISTS:
            values = getattr(self, name)
            for k in idx:
                values[k] = getattr(source, name)[i]
        for k in idx:
            self._spec_obj[k] = self.failure_specs[k]
            self._reason_obj[k] = self._reason(k)

    def _reason(self, i: int) -> str:
        """Why aircraft i's episode has no steady flight after its failure ("" where it has one)."""
        rec = self.recoveries[i]
        return "" if rec is None else rec.reason

    # -- step -----------------------------------------------------------------------------
    def step(self, actions: np.ndarray, active: np.ndarray | None = None) -> None:
        """Advance the aircraft one decision step; results in OBS, R, CODE, TERMS. With an
        ``active`` mask only those aircraft move (and draw turbulence and noise); the others
        keep their state and outputs untouched."""
        self.A[:] = actions
        self.ACTIVE[:] = True if active is None else active
        if self._kernel_call is None:
            self._kernel_call = self._bind_kernel()
        self._kernel_call()

    def _bind_kernel(self):
        """The kernel with its arguments bound. Every argument is an array written in place or
        a constant, so its types never change: the compiled overload for them is looked up
        once (``Dispatcher.compile`` compiles or loads it) and called directly, which skips
        numba's per-call type dispatch over 30 arguments (about half of a single env's step)."""
        fn = _batch_parallel if self.n >= PARALLEL_MIN_BATCH else _batch_serial
        args = (
            self._make_batch(),
            self._auth,
            self.config.n_substeps,
            self._table,
            self.config.ideal_actuators,
            self._cfg,
            self._gust_params,
        )
        entry = fn.compile(tuple(fn.typeof_pyval(a) for a in args))
        return functools.partial(entry, *args)

    def _make_batch(self) -> Batch:
        """The kernel's view of the arrays: built once, as the arrays are only written in place."""
        return Batch(*(getattr(self, spec.name) for spec in STATE_ARRAYS if spec.kernel))

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "_kernel_call"} | {"_kernel_call": None}

    def _draw_start(
        self, rng: np.random.Generator, init: Mapping[str, Any]
    ) -> tuple[AircraftParams, float, float, float, TrimResult | None]:
        """The episode's aircraft, altitude, Mach number and heading, and the start's trim if it
        was solved while drawing. Every random number is drawn in a fixed order, whether or not
        an option overrides it; a drawn start with no cruise trim near the stall is drawn again
        (as the suites' starts are), so wide ranges such as the hard task's work; given starts
        are checked by the caller."""
        c = self.config
        given = "altitude_m" in init or "mach" in init
        perturbed = c.model_uncertainty > 0
        for _ in range(_START_DRAWS):
            # the aircraft of the episode, drawn with its start, so that the start's trim is its own
            # and an aircraft with no trimmable start is drawn again with the start (a clean env
            # draws nothing here and keeps the sequence it had before model uncertainty existed)
            aircraft = self.params.perturbed(c.model_uncertainty, rng) if perturbed else self.params
            h = float(rng.uniform(*c.altitude_range_m))
            mach = float(rng.uniform(*c.mach_range))
            hdg = float(rng.uniform(*c.heading_range_deg))
            if given and not perturbed:
                return aircraft, h, mach, hdg, None
            if given:  # a fixed start: the drawn aircraft must trim there
                start_trim = self._given_trim(aircraft, _number(init, "altitude_m", h), _number(init, "mach", mach))
            else:
                start_trim = self._cruise_trim(aircraft, h, mach)
            if start_trim is not None:
                return aircraft, h, mach, hdg, start_trim
        drawn_what = "start and aircraft (model_uncertainty)" if perturbed else "start"
        raise ValueError(
            f"no {drawn_what} drawn from altitude_range_m = {c.altitude_range_m} and mach_range = {c.mach_range} "
            f"has a cruise trim with alpha <= {MAX_START_ALPHA_DEG} deg ({_START_DRAWS} draws)"
        )

    def _given_trim(self, aircraft: AircraftParams, h: float, mach: float) -> TrimResult | None:
        """The cruise trim of ``aircraft`` at a start the reset options fix, or None if it has none."""
        cond = FlightCondition(altitude_m=h, mach=mach)
        if not aircraft.V_min < cond.airspeed < aircraft.V_max:
            return None
        try:
            return trim_normal(aircraft, cond, initial=self._nominal.values)
        except TrimError:
            return None

    def _cruise_trim(self, aircraft: AircraftParams, h: float, mach: float) -> TrimResult | None:
        """The cruise trim at a drawn start, or None if there is none within the envelope with
        alpha <= ``MAX_START_ALPHA_DEG`` (the suites' margin to the stall)."""
        tr = self._given_trim(aircraft, h, mach)
        return tr if tr is not None and tr.values["alpha"] <= math.radians(MAX_START_ALPHA_DEG) else None

    # -- information ----------------------------------------------------------------------
    def info_batch(self) -> dict[str, Any]:
        """The per-step info of every aircraft, as arrays with a leading batch axis, with
        Gymnasium's ``_key`` masks (True where the key applies to that aircraft). The keys are
        ``INFO_KEYS`` and, where they apply, ``OPTIONAL_INFO_KEYS``; :meth:`info_one` is one
        row of this, so the single and the batched env report the same things."""
        n = self.n
        air = self.Y[:, _INFO_OUTPUTS].T.copy()  # one copy each, rows handed out (contiguous)
        ref = self.REF.T.copy()
        terms = self.TERMS.T.copy()
        out: dict[str, Any] = {
            "t": self.T.copy(),
            "state": self.X.copy(),
            "effectors": self.ACT.copy(),
            "airspeed": air[0],
            "alpha": air[1],
            "beta": air[2],
            "nz": air[3],
            "reference": {"altitude_m": ref[0], "airspeed_m_s": ref[1], "heading": ref[2]},
            "failure": self._spec_obj.copy(),
            "failure_active": self.T >= self.ONSET,
            "recoverable": self.recoverable.copy(),
            "trimmable_at_condition": self.trimmable_at_condition.copy(),
            "reward_terms": dict(zip(REWARD_TERMS, terms, strict=True)),
        }
        masks = dict(zip(_INFO_MASKS, np.ones((len(INFO_KEYS), n), dtype=bool), strict=True))
        if not self.recoverable.all():
            out["recoverable_reason"] = self._reason_obj.copy()
            masks["_recoverable_reason"] = ~self.recoverable
        if self.CODE.any():
            out["termination"] = _TERMINATION_OBJ[self.CODE]
            masks["_termination"] = self.CODE != 0
        if self.config.damage_detection == "generic":
            out["damage_detected"] = self.T >= self.DAMAGE_DETECT
            masks["_damage_detected"] = np.ones(n, dtype=bool)
        return out | masks

    def info_flat_batch(self) -> dict[str, Any]:
        """The info as numeric arrays only, a leading batch axis each (``info_mode="flat"``), for
        batched clients that stack every key (torchrl): the nested ``reference`` and
        ``reward_terms`` become keys of their own (``reference_altitude_m``, ``reward_altitude``,
        ...), ``termination`` its code (``termination_code``, an index into
        ``TERMINATION_REASONS``, 0 while flying), and the failure specs and reasons, which are
        not numbers, stay out (``info_batch`` has them)."""
        n = self.n
        out = self._flat(np.s_[:])
        masks = {f"_{k}": np.ones(n, dtype=bool) for k in out}
        return out | masks

    def info_flat_one(self, i: int) -> dict[str, Any]:
        """Row i of :meth:`info_flat_batch`, without masks."""
        return {k: (v.item() if v.ndim == 0 else v) for k, v in self._flat(i).items()}

    def _flat(self, rows) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {
            "t": self.T[rows].copy(),
            "state": self.X[rows].copy(),
            "effectors": self.ACT[rows].copy(),
            "airspeed": self.Y[rows, Y.V].copy(),
            "alpha": self.Y[rows, Y.alpha].copy(),
            "beta": self.Y[rows, Y.beta].copy(),
            "nz": self.Y[rows, Y.nz].copy(),
            "reference_altitude_m": self.REF[rows, 0].copy(),
            "reference_airspeed_m_s": self.REF[rows, 1].copy(),
            "reference_heading": self.REF[rows, 2].copy(),
            "failure_active": np.asarray(self.T[rows] >= self.ONSET[rows]),
            "recoverable": self.recoverable[rows].copy(),
            "trimmable_at_condition": self.trimmable_at_condition[rows].copy(),
            "termination_code": self.CODE[rows].copy(),
        }
        for k, name in enumerate(REWARD_TERMS):
            out[f"reward_{name}"] = self.TERMS[rows, k].copy()
        if self.config.damage_detection == "generic":
            out["damage_detected"] = np.asarray(self.T[rows] >= self.DAMAGE_DETECT[rows])
        return out

    def info_one(self, i: int) -> dict[str, Any]:
        """The per-step info of aircraft i (SI units): row i of the same key list as
        :meth:`info_batch`, as plain Python values, without masks."""
        y = self.Y[i].tolist()  # Python floats at once: cheaper than a numpy scalar per key
        ref = self.REF[i].tolist()
        t = self.T.item(i)
        info: dict[str, Any] = {
            "t": t,
            "state": self.X[i].copy(),
            "effectors": self.ACT[i].copy(),
            "airspeed": y[Y.V],
            "alpha": y[Y.alpha],
            "beta": y[Y.beta],
            "nz": y[Y.nz],
            "reference": {"altitude_m": ref[0], "airspeed_m_s": ref[1], "heading": ref[2]},
            "failure": self.failure_specs[i],
            "failure_active": t >= self.ONSET.item(i),
            "recoverable": bool(self.recoverable[i]),
            "trimmable_at_condition": bool(self.trimmable_at_condition[i]),
            "reward_terms": dict(zip(REWARD_TERMS, self.TERMS[i].tolist(), strict=True)),
        }
        if not self.recoverable[i]:
            info["recoverable_reason"] = self._reason(i)
        if self.CODE[i]:
            info["termination"] = TERMINATION_REASONS[int(self.CODE[i])]
        if self.config.damage_detection == "generic":
            info["damage_detected"] = t >= self.DAMAGE_DETECT.item(i)
        return info


INFO_KEYS = (
    "t",
    "state",
    "effectors",
    "airspeed",
    "alpha",
    "beta",
    "nz",
    "reference",
    "failure",
    "failure_active",
    "recoverable",
    "trimmable_at_condition",
    "reward_terms",
)
# present only where they apply (damage_detected: with damage_detection="generic", every step)
OPTIONAL_INFO_KEYS = ("recoverable_reason", "termination", "damage_detected")
_INFO_MASKS = tuple(f"_{k}" for k in INFO_KEYS)
_INFO_OUTPUTS = [Y.V, Y.alpha, Y.beta, Y.nz]  # airspeed, alpha, beta, nz


def _object_array(items: Sequence[Any]) -> np.ndarray:
    out = np.empty(len(items), dtype=object)
    for i, v in enumerate(items):
        out[i] = v
    return out


def _checked_options(options: Any) -> tuple[dict[str, Any], Mapping[str, Any]]:
    """Reset options as a dict, and their ``initial`` part, with every key known; the values
    are checked where they are used."""
    if options is not None and not isinstance(options, Mapping):
        raise ValueError(
            f"reset options = {options!r} must be a dict with keys {sorted(_OPTION_KEYS)} (or None), "
            f"got {type(options).__name__}"
        )
    options = dict(options or {})
    extra = set(options) - _OPTION_KEYS
    if extra:
        raise ValueError(f"unknown reset option(s) {sorted(extra, key=str)}; allowed: {sorted(_OPTION_KEYS)}")
    init = options.get("initial")
    init = {} if init is None else init
    if not isinstance(init, Mapping):
        raise ValueError(f"options['initial'] must be a dict with keys {sorted(_INITIAL_KEYS)}, got {init!r}")
    bad = set(init) - _INITIAL_KEYS
    if bad:
        unknown = sorted(bad, key=str)  # str: the keys may be of several types
        raise ValueError(f"unknown key(s) {unknown} in options['initial']; allowed: {sorted(_INITIAL_KEYS)}")
    return options, init


def check_reset_options(options: Any, params: AircraftParams | None = None) -> None:
    """Raise ValueError, naming the bad value, for reset options a reset would refuse: unknown
    keys, an initial value out of its range, a failure spec that does not parse, and with the
    aircraft ``params`` one it refuses (two of a kind, a jam outside the travel, damage that
    leaves no physical aircraft). Whether the start trims is known only at the reset."""
    options, init = _checked_options(options)
    for key in _INITIAL_KEYS:
        _number(init, key, 0.0)
    if "failure" in options:
        try:
            failures = parse_failures(options["failure"])
            if params is not None:
                problem = _unphysical(params, failures, compile_failures(failures, params))
                if problem is not None:
                    raise FailureError(f"{failures_to_spec(failures)} leaves no physical aircraft: {problem}")
        except FailureError as exc:
            raise ValueError(f"options['failure']: {exc}") from None


def _unphysical(aircraft: AircraftParams, failures: Sequence[Any], fault: np.ndarray) -> str | None:
    """Why the aircraft with its damage fully developed is not physical, or None if it is."""
    if fault[F_HAS_DAMAGE] == 0.0:
        return None
    try:
        damaged_params(aircraft, failures)
    except ParamsError as exc:
        return str(exc)
    return None


def _number(d: Mapping[str, Any], key: str, default: float) -> float:
    if key not in d:
        return default
    lo, hi = _RANGE[key]
    v = d[key]
    if not (is_finite(v) and lo <= v <= hi):  # numpy's numbers too, as every other setting takes them
        raise ValueError(f"options['initial'][{key!r}] = {short_repr(v)} must be a number in [{lo}, {hi}]")
    return float(v)
