"""The fault-recovery task for a batch of aircraft: the engine under both envs.

:class:`FaultTask` holds N aircraft (one for ``FaultAircraftEnv``, N for the batched
env). Each decision step runs one compiled kernel per aircraft: map the action to
commands, move the actuators, integrate RK4 substeps, then build the observation,
reward and termination; turbulence and sensor noise are drawn inside it from each
aircraft's counter-based generator (``fault_aircraft_env.rng``). Resets (trim, scenario
draw, recoverability, the episode's generator key) run in Python per aircraft with that
aircraft's own numpy generator, so a batch equals N single envs.
This module knows nothing about Gymnasium, baselines or SB3.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numba import njit, prange

from . import timing
from .checks import UnknownSettingError, is_real, short_repr
from .damage import icing_stall_factor
from .dynamics import N_OUT, body_to_ned_dcm, derivatives
from .failures import (
    F_HAS_DAMAGE,
    N_FAULT,
    FailureError,
    FailureSampler,
    compile_failures,
    failures_to_spec,
    jam_travel,
    parse_failures,
)
from .jit import njit_noalloc
from .params import N_PACKED, AircraftParams, default_params, load_params
from .rng import standard_normals
from .simulate import PARALLEL_MIN_BATCH, STATUS_OK, WORK_SHAPE, actuator_table, advance
from .state import X, Y
from .trim import FlightCondition, TrimError, TrimResult, recoverable_after, trim_normal
from .turbulence import INTENSITY_SIGMA_M_S, N_GUST_PARAMS, N_GUST_STATE, DrydenTurbulence, gust_step

__all__ = [
    "ACTION_AUTHORITY",
    "INFO_KEYS",
    "OBS_CLIP",
    "OBS_LABELS",
    "OBS_OFFSET",
    "OBS_SCALE",
    "OPTIONAL_INFO_KEYS",
    "O_FDI",
    "O_INT",
    "O_POS",
    "REWARD_TERMS",
    "TERMINATION_REASONS",
    "FaultTask",
    "TaskConfig",
]

# --- observation layout: value / scale, clipped to +-OBS_CLIP -----------------------------
OBS_CLIP = 10.0
OBS_LABELS = (
    "h_err",  # (h - h_ref) / 100 m
    "V_err",  # (V - V_ref) / 10 m/s
    "psi_err",  # wrap(psi - psi_ref) / 0.5 rad
    "phi",  # bank / 0.5 rad
    "theta",  # pitch / 0.5 rad
    "alpha",  # / 0.1 rad
    "beta",  # / 0.1 rad
    "p",  # / 0.5 rad/s
    "q",  # / 0.5 rad/s
    "r",  # / 0.5 rad/s
    "h_dot",  # climb rate / 20 m/s
    "altitude",  # (h - 4000 m) / 1000 m
    "airspeed",  # (V - 160 m/s) / 40 m/s
    "int_h_err",  # integral of h_err / altitude_scale_m (the reward scale) dt / 10 s, held in +-OBS_CLIP
    "int_V_err",
    "int_psi_err",
    "pos_dT1",  # effector positions, -1..1 over travel
    "pos_dT2",
    "pos_de",
    "pos_da",
    "pos_dr",
    "pos_ih",
    "fdi_dT1",  # fault-detection signal per effector: 1 once detected
    "fdi_dT2",
    "fdi_de",
    "fdi_da",
    "fdi_dr",
    "fdi_ih",
)
N_OBS = len(OBS_LABELS)
# entries 0 .. O_INT - 1 are (value - OBS_OFFSET) / OBS_SCALE, value in SI units and rad: the one
# definition the kernel's observer and every decoder (baselines.base.decode_batch) use
OBS_SCALE = np.array([100.0, 10.0, 0.5, 0.5, 0.5, 0.1, 0.1, 0.5, 0.5, 0.5, 20.0, 1000.0, 40.0])
OBS_OFFSET = np.array([0.0] * 11 + [4000.0, 160.0])
O_H_ERR, O_V_ERR, O_PSI_ERR, O_PHI, O_THETA, O_ALPHA, O_BETA, O_P, O_Q, O_R, O_HDOT, O_ALT, O_AIRSPEED = range(13)
O_INT = OBS_LABELS.index("int_h_err")  # first of the three error integrals
O_POS = OBS_LABELS.index("pos_dT1")  # first of the six effector positions
O_FDI = OBS_LABELS.index("fdi_dT1")  # first of the six fault-detection flags (exact, never noisy)
assert OBS_SCALE.size == OBS_OFFSET.size == O_INT == OBS_LABELS.index("int_h_err")
INTEGRAL_TIME_S = 10.0
_T_GUST = 12 + N_OBS  # kernel scratch: command (6), errors (6), raw observation, gust (3), normals
_T_NORMALS = _T_GUST + 3
_N_NORMALS = N_GUST_STATE + O_FDI  # per aircraft and step: the gust filters' noise, then the sensors'
N_TMP = _T_NORMALS + _N_NORMALS

REWARD_TERMS = ("altitude", "airspeed", "heading", "bank", "sideslip", "smoothness", "crash")
TERMINATION_REASONS = (
    "",
    "nonfinite",
    "ground_impact",
    "stall",
    "overspeed",
    "underspeed",
    "load_factor",
    "attitude",
    "altitude_loss",
)
_T_NONFINITE, _T_GROUND, _T_STALL, _T_OVER, _T_UNDER, _T_LOAD, _T_ATT, _T_ALT = range(1, 9)
_TERMINATION_OBJ = np.array(TERMINATION_REASONS, dtype=object)  # indexed by code: the batch info's reasons

# action half-range about the trim ("trim_offset" mode): throttle ratio, then rad
ACTION_AUTHORITY = np.array([1.0, 1.0, math.radians(25.0), math.radians(25.0), math.radians(30.0), math.radians(9.0)])

# cfg vector layout for the kernel
_C_W = 0  # 6 weights: altitude, airspeed, heading, bank, sideslip, smoothness
_C_S = 6  # 6 scales (SI): m, m/s, rad, rad, rad, action units
_C_PEN = 12
_C_ALTLOSS = 13
_C_ABS = 14
_C_DT = 15
_C_ALPHA_MAX = 16
_C_ALPHA_MIN = 17
_C_VMAX = 18
_C_VMIN = 19
_C_NZMAX = 20
_C_NZMIN = 21
_C_PHIMAX = 22
_C_THMAX = 23
_C_NOISE = 24  # sensor noise std (observation units)
_C_TURB = 25  # 1 with turbulence
_C_WIND = 26  # 3: mean wind, NED
_N_CFG = 29


@njit_noalloc
def _observe(x, y, act, t, ref, integ, detect, table, noise, bias, obs, raw):
    V = y[Y.V]
    sth, cth = math.sin(x[X.theta]), math.cos(x[X.theta])
    hdot = x[X.u] * sth - x[X.v] * math.sin(x[X.phi]) * cth - x[X.w] * math.cos(x[X.phi]) * cth
    raw[O_H_ERR] = x[X.h] - ref[0]
    raw[O_V_ERR] = V - ref[1]
    raw[O_PSI_ERR] = (x[X.psi] - ref[2] + math.pi) % (2.0 * math.pi) - math.pi
    raw[O_PHI] = x[X.phi]
    raw[O_THETA] = x[X.theta]
    raw[O_ALPHA] = y[Y.alpha]
    raw[O_BETA] = y[Y.beta]
    raw[O_P] = x[X.p]
    raw[O_Q] = x[X.q]
    raw[O_R] = x[X.r]
    raw[O_HDOT] = hdot
    raw[O_ALT] = x[X.h]
    raw[O_AIRSPEED] = V
    for k in range(O_INT):  # one layout: OBS_OFFSET and OBS_SCALE, shared with the decoders
        raw[k] = (raw[k] - OBS_OFFSET[k]) / OBS_SCALE[k]
    for k in range(3):
        raw[O_INT + k] = integ[k]
    for c in range(6):
        lo = table[c, 0]
        hi = table[c, 1]
        raw[O_POS + c] = 2.0 * (act[c] - lo) / (hi - lo) - 1.0
        raw[O_FDI + c] = 1.0 if t >= detect[c] else 0.0
    for i in range(N_OBS):
        v = raw[i]
        if i < O_FDI:  # sensors are noisy; the detection flags are not
            v += noise[i] + bias[i]
        obs[i] = min(max(v, -OBS_CLIP), OBS_CLIP)


@njit_noalloc
def _task_step(
    x,
    act,
    jam,
    action,
    ucen,
    auth,
    fault,
    wind,
    t,
    n_sub,
    p,
    pd,
    table,
    ideal,
    ref,
    integ,
    detect,
    prev_a,
    noise,
    bias,
    key,
    step,
    gust_state,
    gust_params,
    cfg,
    y,
    obs,
    terms,
    work,
    tmp,
):
    """One decision step of one aircraft; returns (reward, termination code).
    ``work`` is ``WORK_SHAPE`` scratch, ``tmp`` scratch of length ``N_TMP``. Turbulence and
    sensor noise are drawn here from the aircraft's counter-based generator: Philox under
    its episode ``key`` at counter ``step``, so they depend on nothing but the aircraft.
    ``p`` is the aircraft flown (packed), ``pd`` scratch for its damaged model."""
    dt_ctrl = cfg[_C_DT]
    dt = dt_ctrl / n_sub
    if cfg[_C_TURB] > 0.0 or cfg[_C_NOISE] > 0.0:
        z = tmp[_T_NORMALS : _T_NORMALS + _N_NORMALS]
        standard_normals(key, step, z, _N_NORMALS)
        if cfg[_C_TURB] > 0.0:  # the gust of this step, in NED axes at the attitude it starts from
            g = tmp[_T_GUST : _T_GUST + 3]
            gust_step(gust_state, z, gust_params, g)
            _body_to_ned(x, g, wind)
            for k in range(3):
                wind[k] += cfg[_C_WIND + k]
        if cfg[_C_NOISE] > 0.0:
            for k in range(O_FDI):
                noise[k] = cfg[_C_NOISE] * z[N_GUST_STATE + k]
    cmd = tmp[0:6]
    du = 0.0
    for c in range(6):
        a = min(max(action[c], -1.0), 1.0)
        du += abs(a - prev_a[c])
        prev_a[c] = a
        if cfg[_C_ABS] > 0.0:
            cmd[c] = table[c, 0] + 0.5 * (a + 1.0) * (table[c, 1] - table[c, 0])
        else:
            cmd[c] = ucen[c] + a * auth[c]
    du /= 6.0
    status = advance(x, act, jam, cmd, fault, wind, t, dt, n_sub, p, pd, table, ideal, y, work)
    t_new = t + dt_ctrl
    for k in range(7):
        terms[k] = 0.0
    if status != STATUS_OK:
        for i in range(N_OBS):
            obs[i] = 0.0
        terms[6] = -cfg[_C_PEN]
        return -cfg[_C_PEN], _T_NONFINITE
    V = y[Y.V]
    e = tmp[6:12]
    e[0] = x[X.h] - ref[0]
    e[1] = V - ref[1]
    e[2] = (x[X.psi] - ref[2] + math.pi) % (2.0 * math.pi) - math.pi
    e[3] = x[X.phi]
    e[4] = y[Y.beta]
    e[5] = du
    reward = 1.0
    for k in range(6):
        c = min(abs(e[k]) / cfg[_C_S + k], 1.0)
        terms[k] = -cfg[_C_W + k] * c
        reward += terms[k]
    reward = max(reward, 0.0)  # weights sum to <= 1; only rounding could go below 0
    for k in range(3):
        integ[k] = min(max(integ[k] + e[k] / cfg[_C_S + k] * dt_ctrl / INTEGRAL_TIME_S, -OBS_CLIP), OBS_CLIP)
    _observe(x, y, act, t_new, ref, integ, detect, table, noise, bias, obs, tmp[12 : 12 + N_OBS])
    code = 0
    alpha_max = cfg[_C_ALPHA_MAX]
    if fault[F_HAS_DAMAGE] != 0.0:  # ice lowers the stall angle
        alpha_max *= icing_stall_factor(fault, t_new)
    if x[X.h] <= 0.0:
        code = _T_GROUND
    elif y[Y.alpha] > alpha_max or y[Y.alpha] < cfg[_C_ALPHA_MIN]:
        code = _T_STALL
    elif V > cfg[_C_VMAX]:
        code = _T_OVER
    elif V < cfg[_C_VMIN]:
        code = _T_UNDER
    elif y[Y.nz] > cfg[_C_NZMAX] or y[Y.nz] < cfg[_C_NZMIN]:
        code = _T_LOAD
    elif abs(x[X.phi]) > cfg[_C_PHIMAX] or abs(x[X.theta]) > cfg[_C_THMAX]:
        code = _T_ATT
    elif ref[0] - x[X.h] > cfg[_C_ALTLOSS]:
        code = _T_ALT
    if code != 0:
        terms[6] = -cfg[_C_PEN]
        return -cfg[_C_PEN], code
    return reward, 0


class Batch(NamedTuple):
    """The per-aircraft arrays the batched kernel reads and writes (first axis: aircraft)."""

    X: np.ndarray  # (n, 12) state
    ACT: np.ndarray  # (n, 6) effector positions
    JAM: np.ndarray  # (n, 4) latched jam positions (NaN until a jam latches)
    A: np.ndarray  # (n, 6) actions
    UCEN: np.ndarray  # (n, 6) action centre (the pre-failure trim)
    FAULT: np.ndarray  # (n, N_FAULT) fault table
    PAR: np.ndarray  # (n, N_PACKED) the aircraft each flies (the nominal one but for model uncertainty)
    WIND: np.ndarray  # (n, 3) wind, NED
    T: np.ndarray  # (n,) time
    REF: np.ndarray  # (n, 3) references
    INTEG: np.ndarray  # (n, 3) error integrals
    DETECT: np.ndarray  # (n, 6) detection times
    PREV: np.ndarray  # (n, 6) previous actions
    NOISE: np.ndarray  # (n, N_OBS) sensor noise of this step
    BIAS: np.ndarray  # (n, N_OBS) sensor bias of the episode
    KEY: np.ndarray  # (n, 2) uint64: the episode's key of the counter-based generator
    STEP: np.ndarray  # (n,) int64: decision steps taken in the episode (the generator's counter)
    GUST: np.ndarray  # (n, N_GUST_STATE) Dryden filter states
    GUST_LEVEL: np.ndarray  # (n,) int64: row of the gust parameters each aircraft flies
    Y: np.ndarray  # (n, N_OUT) outputs
    OBS: np.ndarray  # (n, N_OBS) observations
    TERMS: np.ndarray  # (n, 7) reward terms
    R: np.ndarray  # (n,) rewards
    CODE: np.ndarray  # (n,) termination codes
    ACTIVE: np.ndarray  # (n,) bool: only these aircraft are stepped


@njit_noalloc
def _step_one(b, i, k, auth, n_sub, table, ideal, cfg, gust_params, work, tmp, pd):
    """``_task_step`` for aircraft ``i`` of the batch with scratch row ``k``. Its 29 views of
    row ``i`` are made here, without reference counting (``jit.njit_noalloc``), rather than in
    the threaded loop, where each would be an atomic update of a count both threads share."""
    return _task_step(
        b.X[i],
        b.ACT[i],
        b.JAM[i],
        b.A[i],
        b.UCEN[i],
        auth,
        b.FAULT[i],
        b.WIND[i],
        b.T[i],
        n_sub,
        b.PAR[i],
        pd[k],
        table,
        ideal,
        b.REF[i],
        b.INTEG[i],
        b.DETECT[i],
        b.PREV[i],
        b.NOISE[i],
        b.BIAS[i],
        b.KEY[i],
        b.STEP[i],
        b.GUST[i],
        gust_params[b.GUST_LEVEL[i]],
        cfg,
        b.Y[i],
        b.OBS[i],
        b.TERMS[i],
        work[k],
        tmp[k],
    )


def _batch_kernel(parallel: bool):
    """The batched task kernel, compiled serial or threaded. ``parallel`` is read in the body,
    so it is a closure variable: numba's cache key includes closure variables, and the two
    compiled copies cache apart instead of one loading the other's machine code."""

    @njit(cache=True, parallel=parallel)
    def kernel(b, auth, n_sub, table, ideal, cfg, gust_params):
        n = b.X.shape[0]
        threaded = parallel
        work = np.empty((n if threaded else 1, *WORK_SHAPE))
        tmp = np.empty((n if threaded else 1, N_TMP))
        pd = np.empty((n if threaded else 1, N_PACKED))
        R, CODE = b.R, b.CODE  # parfor drops stores through a tuple's attribute (b.R[i] = ...)
        for i in prange(n):
            if not b.ACTIVE[i]:
                continue
            k = i if threaded else 0
            R[i], CODE[i] = _step_one(b, i, k, auth, n_sub, table, ideal, cfg, gust_params, work, tmp, pd)
        # the clocks, in a loop of their own: stores to more arrays in the threaded loop above
        # came out lost (numba 0.68 parfor; test_threaded_kernel_equals_single_envs catches it)
        T, STEP, dt = b.T, b.STEP, cfg[_C_DT]
        for i in range(n):
            if b.ACTIVE[i]:
                T[i] += dt
                STEP[i] += 1

    return kernel


_batch_serial = _batch_kernel(False)
_batch_parallel = _batch_kernel(True)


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
        Constant wind, north-east-down, m/s.
    sensor_noise : float, default 0.0
        Standard deviation of white noise on observation entries 0-21, in scaled units, >= 0.
    sensor_bias : float, default 0.0
        Standard deviation of a per-episode bias on the same entries, scaled units, >= 0.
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
            or not all(is_real(p) and math.isfinite(p) for p in self.failure_probabilities)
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
        if levels is not None and (not levels or any(v not in INTENSITY_SIGMA_M_S for v in levels)):
            raise ValueError(
                f"turbulence = {self.turbulence!r}: allowed None, 'light', 'moderate', 'severe', or a list of them"
            )
        if not (is_real(self.combined_probability) and 0.0 <= self.combined_probability <= 1.0):
            raise ValueError(f"combined_probability = {self.combined_probability!r} must be a number in [0, 1]")
        for name in _NONNEGATIVE_FIELDS:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} = {v!r} must be a non-negative number")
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
            or not all(is_real(w) and math.isfinite(w) for w in self.wind_ned_m_s)
        ):
            raise ValueError(f"wind_ned_m_s = {self.wind_ned_m_s!r} must be three finite numbers (m/s)")
        if self.jam_range_deg is not None:
            if not isinstance(self.jam_range_deg, Mapping):
                raise ValueError(f"jam_range_deg = {self.jam_range_deg!r} must map a surface to a (low, high) pair")
            for surf, rng in self.jam_range_deg.items():
                _pair(f"jam_range_deg[{surf!r}]", rng)
        try:
            sampler = self.sampler()  # failure types, probabilities and ranges
        except FailureError as exc:
            raise ValueError(str(exc)) from None
        params = self.load_params()  # a bad aircraft file fails here, not at the first reset
        _check_jam_travel(sampler, params)
        _check_envelope_start(self, params)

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

_INITIAL_KEYS = {"altitude_m", "mach", "heading_deg"}
MAX_START_ALPHA_DEG = 10.0  # drawn starts keep this margin to the stall (as the suites' do)
_START_DRAWS = 100
_OPTION_KEYS = {"failure", "initial"}


class FaultTask:
    """N aircraft flying the fault-recovery task (see module docstring)."""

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
        self.X = np.zeros((n, 12))
        self.ACT = np.zeros((n, 6))
        self.JAM = np.full((n, 4), np.nan)
        self.FAULT = np.zeros((n, N_FAULT))
        self.PAR = np.tile(self.params.packed(), (n, 1))  # writeable: the kernels' one array type
        self.DAMAGE_DETECT = np.full(n, np.inf)  # when the generic damage flag rises
        self.WIND = np.zeros((n, 3))
        self.T = np.zeros(n)
        self.REF = np.zeros((n, 3))
        self.INTEG = np.zeros((n, 3))
        self.DETECT = np.full((n, 6), np.inf)
        self.PREV = np.zeros((n, 6))
        self.UCEN = np.zeros((n, 6))
        self.NOISE = np.zeros((n, N_OBS))
        self.BIAS = np.zeros((n, N_OBS))
        self.KEY = np.zeros((n, 2), dtype=np.uint64)
        self.GUST = np.zeros((n, N_GUST_STATE))
        self.Y = np.zeros((n, N_OUT))
        self.OBS = np.zeros((n, N_OBS), dtype=np.float32)
        self.TERMS = np.zeros((n, 7))
        self.R = np.zeros(n)
        self.CODE = np.zeros(n, dtype=np.int64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.A = np.zeros((n, 6))  # the actions of the step being taken
        self.ACTIVE = np.ones(n, dtype=np.bool_)
        self._kernel_call: Any = None  # the bound kernel: built on first use (and again after unpickling)
        self.trims: list[TrimResult | None] = [None] * n
        # the aircraft each flies: the nominal one (``params``, what controllers know) unless
        # ``model_uncertainty`` draws another per episode
        self.aircraft: list[AircraftParams] = [self.params] * n
        self.failures: list[tuple] = [()] * n
        self.failure_specs: list[list[dict]] = [[] for _ in range(n)]
        self.recoverable = np.ones(n, dtype=bool)
        self.recoverable_reason: list[str] = [""] * n
        # the same per-episode facts as the infos hand them out, kept up to date by reset_one
        # so that a step's info costs no Python loop over the aircraft
        self.ONSET = np.full(n, np.inf)  # first failure onset, s
        self._spec_obj = _object_array(self.failure_specs)
        self._reason_obj = _object_array(self.recoverable_reason)
        self._wind_mean = np.asarray(config.wind_ned_m_s, dtype=float)
        self._turb = None  # one set of filters per level; aircraft i flies level TURB_LEVEL[i]
        self._gust_params = np.zeros((1, N_GUST_PARAMS))
        self.TURB_LEVEL = np.zeros(n, dtype=np.int64)
        levels = config.turbulence_levels
        if levels is not None:
            V = self._nominal.condition.airspeed
            self._turb = [DrydenTurbulence(level, config.dt, V) for level in levels]
            self._gust_params = np.array([t.packed() for t in self._turb])
        self._noisy = config.sensor_noise > 0.0

    # -- reset ----------------------------------------------------------------------------
    _ARRAYS = (
        "X",
        "ACT",
        "JAM",
        "FAULT",
        "PAR",
        "DAMAGE_DETECT",
        "WIND",
        "T",
        "REF",
        "INTEG",
        "DETECT",
        "PREV",
        "UCEN",
        "NOISE",
        "BIAS",
        "KEY",
        "GUST",
        "Y",
        "OBS",
        "TERMS",
        "R",
        "CODE",
        "steps",
        "recoverable",
        "TURB_LEVEL",
        "ONSET",
    )
    _LISTS = ("trims", "failures", "failure_specs", "recoverable_reason", "aircraft")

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
                self._reason_obj[i] = self.recoverable_reason[i]
            for gid, g in gens.items():
                g.bit_generator.state = states[gid]
            raise

    def reset_one(self, i: int, rng: np.random.Generator, options: Mapping[str, Any] | None = None) -> None:
        """Trimmed cruise for aircraft i with a drawn (or given) initial condition and failure.
        Every check that can fail runs before aircraft i is touched; :meth:`reset_many` also
        puts its generator back."""
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(
                f"reset options = {options!r} must be a dict with keys {sorted(_OPTION_KEYS)} (or None), "
                f"got {type(options).__name__}"
            )
        options = dict(options or {})
        extra = set(options) - _OPTION_KEYS
        if extra:
            raise ValueError(f"unknown reset option(s) {sorted(extra)}; allowed: {sorted(_OPTION_KEYS)}")
        c = self.config
        init = options.get("initial")
        init = {} if init is None else init
        if not isinstance(init, Mapping):
            raise ValueError(f"options['initial'] must be a dict with keys {sorted(_INITIAL_KEYS)}, got {init!r}")
        bad = set(init) - _INITIAL_KEYS
        if bad:
            raise ValueError(f"unknown key(s) {sorted(bad)} in options['initial']; allowed: {sorted(_INITIAL_KEYS)}")
        # draw every random number in a fixed order, whether or not an option overrides it; a
        # drawn start with no cruise trim near the stall is drawn again (as the suites' starts
        # are), so wide ranges such as the hard task's work; given starts are checked below
        given = "altitude_m" in init or "mach" in init
        perturbed = c.model_uncertainty > 0
        start_trim = None
        for _ in range(_START_DRAWS):
            # the aircraft of the episode, drawn with its start, so that the start's trim is its own
            # and an aircraft with no trimmable start is drawn again with the start (a clean env
            # draws nothing here and keeps the sequence it had before model uncertainty existed)
            aircraft = self.params.perturbed(c.model_uncertainty, rng) if perturbed else self.params
            h = float(rng.uniform(*c.altitude_range_m))
            mach = float(rng.uniform(*c.mach_range))
            hdg = float(rng.uniform(*c.heading_range_deg))
            if given and not perturbed:
                break
            if given:  # a fixed start: the drawn aircraft must trim there
                start_trim = self._given_trim(
                    aircraft, _number(init, "altitude_m", h, 100.0, 12000.0), _number(init, "mach", mach, 0.2, 0.8)
                )
            else:
                start_trim = self._cruise_trim(aircraft, h, mach)
            if start_trim is not None:
                break
        else:
            drawn_what = "start and aircraft (model_uncertainty)" if perturbed else "start"
            raise ValueError(
                f"no {drawn_what} drawn from altitude_range_m = {c.altitude_range_m} and mach_range = {c.mach_range} "
                f"has a cruise trim with alpha <= {MAX_START_ALPHA_DEG} deg ({_START_DRAWS} draws)"
            )
        drawn = self._sampler.sample(rng)
        levels = c.turbulence_levels
        level = int(rng.integers(len(levels))) if levels is not None and len(levels) > 1 else 0
        h = _number(init, "altitude_m", h, 100.0, 12000.0)
        mach = _number(init, "mach", mach, 0.2, 0.8)
        hdg = _number(init, "heading_deg", hdg, -360.0, 720.0)
        spec = options["failure"] if "failure" in options else drawn
        failures = parse_failures(spec)
        fault = compile_failures(failures, aircraft)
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
        self.trims[i] = tr
        self.aircraft[i] = aircraft
        self.PAR[i] = aircraft.packed()
        self.FAULT[i] = fault
        self.TURB_LEVEL[i] = level
        self.failures[i] = failures
        self.failure_specs[i] = failures_to_spec(failures)
        self.X[i] = tr.x
        self.ACT[i] = tr.u
        self.UCEN[i] = tr.u
        self.JAM[i] = np.nan
        self.T[i] = 0.0
        self.steps[i] = 0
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
        self.BIAS[i] = rng.normal(0.0, c.sensor_bias, N_OBS) if c.sensor_bias > 0 else 0.0
        self.BIAS[i, O_FDI:] = 0.0
        self.NOISE[i] = 0.0
        if self._turb is not None:
            self.GUST[i] = self._turb[self.TURB_LEVEL[i]].stationary(rng)
        self.WIND[i] = self._wind_mean
        self.recoverable[i], self.recoverable_reason[i] = recoverable_after(aircraft, cond, failures, tr)
        self.ONSET[i] = min((f.onset_s for f in failures), default=math.inf)
        self._spec_obj[i] = self.failure_specs[i]
        self._reason_obj[i] = self.recoverable_reason[i]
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
        return Batch(
            self.X,
            self.ACT,
            self.JAM,
            self.A,
            self.UCEN,
            self.FAULT,
            self.PAR,
            self.WIND,
            self.T,
            self.REF,
            self.INTEG,
            self.DETECT,
            self.PREV,
            self.NOISE,
            self.BIAS,
            self.KEY,
            self.steps,
            self.GUST,
            self.TURB_LEVEL,
            self.Y,
            self.OBS,
            self.TERMS,
            self.R,
            self.CODE,
            self.ACTIVE,
        )

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "_kernel_call"} | {"_kernel_call": None}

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
            "reward_terms": dict(zip(REWARD_TERMS, self.TERMS[i].tolist(), strict=True)),
        }
        if not self.recoverable[i]:
            info["recoverable_reason"] = self.recoverable_reason[i]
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


def _number(d: Mapping[str, Any], key: str, default: float, lo: float, hi: float) -> float:
    if key not in d:
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or not lo <= v <= hi:
        raise ValueError(f"options['initial'][{key!r}] = {v!r} must be a number in [{lo}, {hi}]")
    return float(v)


@njit_noalloc
def _body_to_ned(x, v, out):
    """out = C_bn v: a body-axis vector in north-east-down axes (scalar, deterministic)."""
    c11, c12, c13, c21, c22, c23, c31, c32, c33 = body_to_ned_dcm(
        math.cos(x[X.phi]),
        math.sin(x[X.phi]),
        math.cos(x[X.theta]),
        math.sin(x[X.theta]),
        math.cos(x[X.psi]),
        math.sin(x[X.psi]),
    )
    out[0] = c11 * v[0] + c12 * v[1] + c13 * v[2]
    out[1] = c21 * v[0] + c22 * v[1] + c23 * v[2]
    out[2] = c31 * v[0] + c32 * v[1] + c33 * v[2]
