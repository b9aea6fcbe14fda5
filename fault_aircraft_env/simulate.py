"""Actuators, failures and fixed-step RK4 around the one model, for one aircraft or a batch.

The compiled :func:`advance` moves one aircraft through ``n_sub`` RK4 substeps with its
actuators and failures; the task kernel (``task.FaultTask``) calls it for each aircraft
of a batch, so one aircraft and N aircraft run the same code. :func:`simulate` is the
Python helper that flies a control schedule or a controller through failure events
and returns the time history.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from .damage import apply_damage, damage_events
from .dynamics import N_OUT, derivatives, eom
from .failures import F_HAS_DAMAGE, compile_failures, engine_state, jam_angle, jam_onset, parse_failures
from .jit import njit_noalloc
from .params import N_PACKED, AircraftParams
from .state import Y

__all__ = [
    "STATUS_NONFINITE",
    "STATUS_OK",
    "STATUS_OUT_OF_MODEL",
    "SimResult",
    "actuator_table",
    "advance",
    "rk4_step",
    "simulate",
]

STATUS_OK = 0
STATUS_NONFINITE = 1
# the state left the model's domain: the body x airspeed reached 0 (the aircraft flies
# tail first, alpha beyond +-90 deg), where a linear aerodynamic model of attached flow means
# nothing; the equations of motion themselves (body-axis velocities) have no singularity there
STATUS_OUT_OF_MODEL = 2
EVENT_EPS_S = 1e-9  # an event this close to a step boundary happens at the boundary (clocks are sums of dt)


def actuator_table(params: AircraftParams) -> np.ndarray:
    """(6, 4) array of [min, max, rate limit, lag time constant] per effector channel."""
    p = params
    return np.array(
        [
            [p.dT_min, p.dT_max, p.dT_rate, p.dT_tau],
            [p.dT_min, p.dT_max, p.dT_rate, p.dT_tau],
            [p.de_min, p.de_max, p.surface_rate, p.surface_tau],
            [p.da_min, p.da_max, p.surface_rate, p.surface_tau],
            [p.dr_min, p.dr_max, p.surface_rate, p.surface_tau],
            [p.ih_min, p.ih_max, p.ih_rate, p.ih_tau],
        ]
    )


@njit_noalloc
def actuator_targets(act, cmd, fault, jam_pos, t, table, target):
    """Where each effector is driven from time ``t``: its command clipped to travel, or, for a
    jammed surface, its jam angle. At onset a jam latches its angle (or, for a NaN angle,
    where the surface is) into ``jam_pos``."""
    for c in range(6):
        tg = min(max(cmd[c], table[c, 0]), table[c, 1])
        if c >= 2 and t >= jam_onset(fault, c) - EVENT_EPS_S:
            s = c - 2
            if math.isnan(jam_pos[s]):
                ang = jam_angle(fault, c)
                jam_pos[s] = act[c] if math.isnan(ang) else ang
            tg = jam_pos[s]
        target[c] = tg


@njit_noalloc
def actuator_positions(act, target, s, table, ideal, out):
    """Effector positions ``s`` seconds after ``act``, driven toward ``target``: at once for
    ideal actuators (the thesis runs), else a first-order lag (exact discretisation) with
    a rate limit."""
    tau = math.nan
    gain = 0.0
    for c in range(6):
        if ideal:
            out[c] = target[c]
        else:
            if table[c, 3] != tau:  # channels share lags (both engines; the three surfaces)
                tau = table[c, 3]
                gain = 1.0 - math.exp(-s / tau)
            step = (target[c] - act[c]) * gain
            lim = table[c, 2] * s
            out[c] = act[c] + min(max(step, -lim), lim)


@njit_noalloc
def rk4_step(x, a0, ah, a1, fault, wind, t, dt, p, y, work):
    """One classical RK4 step of ``x`` in place (thesis 3.2), with the effectors where they are
    at each stage time (``a0`` at t, ``ah`` at t + dt/2, ``a1`` at t + dt) and the engines'
    thrust availability and windmilling likewise. ``y`` gets the outputs at the start;
    ``work`` is (6, 12) scratch (stage slopes, stage state, a row for the later stages'
    outputs, which they leave alone: they need only the derivatives)."""
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xt = work[4]
    ys = work[5]
    ea, eb, wa, wb = engine_state(fault, t)
    eom(x, a0, ea, eb, wa, wb, wind, p, k1, y)
    for i in range(12):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    ea, eb, wa, wb = engine_state(fault, t + 0.5 * dt)
    eom(xt, ah, ea, eb, wa, wb, wind, p, k2, ys, False)
    for i in range(12):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    eom(xt, ah, ea, eb, wa, wb, wind, p, k3, ys, False)
    for i in range(12):
        xt[i] = x[i] + dt * k3[i]
    ea, eb, wa, wb = engine_state(fault, t + dt)
    eom(xt, a1, ea, eb, wa, wb, wind, p, k4, ys, False)
    for i in range(12):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit_noalloc
def next_event(fault, jam_pos, t, t_end):
    """The first time in (t, t_end) where the inputs to the model jump or kink (a jam that
    has not latched yet, an engine's loss starting or ending its ramp), else t_end: RK4 is
    fourth order only across smooth inputs, so a step is split there."""
    te = t_end
    lo = t + EVENT_EPS_S
    for c in range(2, 6):
        on = jam_onset(fault, c)
        if math.isnan(jam_pos[c - 2]) and lo < on < te - EVENT_EPS_S:
            te = on
    for e in range(2):
        on = fault[3 * e]
        for tk in (on, on + max(fault[3 * e + 1], 0.0)):
            if lo < tk < te - EVENT_EPS_S:
                te = tk
    return damage_events(fault, lo, te, EVENT_EPS_S)


WORK_SHAPE = (9, 12)  # scratch for advance(): RK4 (6 rows), then targets, mid and end positions
assert N_OUT <= WORK_SHAPE[1]


@njit_noalloc
def advance(x, act, jam_pos, cmd, fault, wind, t0, dt, n_sub, p, pd, table, ideal, y, work):
    """Advance one aircraft by ``n_sub`` substeps of ``dt`` from time ``t0``.

    A substep that holds an event (``next_event``) is split there, so a jam latches the
    surface where it is at its onset time. Returns STATUS_OK, or STATUS_NONFINITE if the
    state stopped being finite (the caller ends the episode; nothing is raised from
    compiled code). ``y`` holds the outputs at the final state; ``work`` is scratch of
    ``WORK_SHAPE``. ``p`` is the intact aircraft (packed); an aircraft whose fault row
    holds damage flies ``pd`` (scratch of ``N_PACKED``), the damaged model that
    ``damage.apply_damage`` writes at the middle of each RK4 step (steps are split where
    damage steps or a ramp kinks, so within one the model changes at most linearly).
    """
    damaged = fault[F_HAS_DAMAGE] != 0.0
    target = work[6, :6]
    ah = work[7, :6]
    a1 = work[8, :6]
    t = t0
    for _ in range(n_sub):
        t_end = t + dt
        while t < t_end:
            te = next_event(fault, jam_pos, t, t_end)
            h = te - t
            actuator_targets(act, cmd, fault, jam_pos, t, table, target)
            if ideal:
                for c in range(6):
                    act[c] = target[c]
            actuator_positions(act, target, 0.5 * h, table, ideal, ah)
            actuator_positions(act, target, h, table, ideal, a1)
            if damaged:
                apply_damage(p, fault, t + 0.5 * h, pd)
                rk4_step(x, act, ah, a1, fault, wind, t, h, pd, y, work)
            else:
                rk4_step(x, act, ah, a1, fault, wind, t, h, p, y, work)
            for c in range(6):
                act[c] = a1[c]
            t = te
            for i in range(12):
                if not math.isfinite(x[i]):
                    return STATUS_NONFINITE
            if x[0] <= 0.0:  # flying tail first: outside the aerodynamic model (STATUS_OUT_OF_MODEL)
                return STATUS_OUT_OF_MODEL
    ea, eb, wa, wb = engine_state(fault, t)
    if damaged:
        apply_damage(p, fault, t, pd)
        eom(x, act, ea, eb, wa, wb, wind, pd, work[0], y)
    else:
        eom(x, act, ea, eb, wa, wb, wind, p, work[0], y)
    for i in range(N_OUT):
        if not math.isfinite(y[i]):
            return STATUS_NONFINITE
    return STATUS_OK


PARALLEL_MIN_BATCH = 32  # below this, thread start-up costs more than it saves (the task kernel's threads)


@dataclasses.dataclass
class SimResult:
    """Time history of a simulation: ``t`` (n,), ``x`` (n, 12), ``u`` effector positions
    (n, 6), ``cmd`` commands (n, 6), ``y`` outputs (n, N_OUT) indexed by ``state.Y``.
    ``crash_time_s`` is the interpolated ground-impact time, or None."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    cmd: np.ndarray
    y: np.ndarray
    crash_time_s: float | None
    status: str

    def output(self, name: str) -> np.ndarray:
        return self.y[:, Y[name]]


def simulate(
    params: AircraftParams,
    x0: np.ndarray,
    u0: np.ndarray,
    t_end: float,
    control: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | np.ndarray | None = None,
    failures=None,
    dt: float = 0.02,
    ideal_actuators: bool = True,
    wind_ned: np.ndarray | None = None,
    stop_on_ground: bool = True,
) -> SimResult:
    """Fly the aircraft from ``(x0, u0)`` to ``t_end`` with RK4 steps of ``dt``.

    Parameters
    ----------
    control : None holds ``u0``; an array of shape (6,) is a constant command; a callable
        ``control(t, x, y) -> cmd`` is a schedule or feedback controller, called once per step.
    failures : failure spec(s), see :func:`fault_aircraft_env.failures.parse_failures`.
    ideal_actuators : instant actuators with travel limits only (the thesis runs).
    stop_on_ground : stop at ground impact (h = 0), recording the interpolated time.
    """
    fault = compile_failures(parse_failures(failures), params)
    p = params.packed()
    pd = np.empty(N_PACKED)
    table = actuator_table(params)
    wind = np.zeros(3) if wind_ned is None else np.asarray(wind_ned, dtype=float)
    n = round(t_end / dt)
    x = np.array(x0, dtype=float)
    act = np.array(u0, dtype=float)
    jam = np.full(4, np.nan)
    y = np.empty(N_OUT)
    work = np.empty(WORK_SHAPE)
    xs, us, cs, ys, ts = [], [], [], [], []
    _, y[:] = derivatives(x, act, params, with_outputs=True)  # outputs at the start
    hold = act.copy() if control is None else np.asarray(control, dtype=float) if not callable(control) else None
    crash = None
    status = "time_limit"
    for i in range(n + 1):
        t = i * dt
        if hold is not None:
            cmd = hold
        else:
            assert callable(control)
            cmd = np.asarray(control(t, x.copy(), y.copy()), dtype=float)
        ts.append(t)
        xs.append(x.copy())
        us.append(act.copy())
        cs.append(cmd.copy())
        ys.append(y.copy())
        if i == n:
            break
        h_before = x[11]
        code = advance(x, act, jam, cmd, fault, wind, t, dt, 1, p, pd, table, ideal_actuators, y, work)
        if code != STATUS_OK:
            status = "out_of_model" if code == STATUS_OUT_OF_MODEL else "nonfinite"
            break
        if stop_on_ground and x[11] <= 0.0:
            crash = t + dt * h_before / (h_before - x[11])
            status = "ground_impact"
            ts.append(t + dt)
            xs.append(x.copy())
            us.append(act.copy())
            cs.append(cmd.copy())
            ys.append(y.copy())
            break
    return SimResult(np.array(ts), np.array(xs), np.array(us), np.array(cs), np.array(ys), crash, status)
