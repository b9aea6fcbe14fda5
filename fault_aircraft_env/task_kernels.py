"""The compiled step of the fault-recovery task: per aircraft, map the action to commands,
move the actuators, integrate RK4 substeps, then build the observation, reward and
termination (:func:`_task_step`); and the batched kernel over a :data:`Batch`, serial or
threaded. Turbulence and sensor noise are drawn inside from each aircraft's counter-based
generator (``fault_aircraft_env.rng``).
"""

from __future__ import annotations

import collections
import math

import numpy as np
from numba import njit, prange

from .damage import icing_stall_factor
from .dynamics import body_to_ned_dcm
from .failures import F_HAS_DAMAGE
from .jit import njit_noalloc
from .params import N_PACKED
from .rng import standard_normals
from .simulate import STATUS_OK, STATUS_OUT_OF_MODEL, WORK_SHAPE, advance
from .state import X, Y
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
    _N_TMP_NORMALS,
    _TMP_GUST,
    _TMP_NORMALS,
    CODE_ALTITUDE_LOSS,
    CODE_ATTITUDE,
    CODE_GROUND,
    CODE_LOAD_FACTOR,
    CODE_NONFINITE,
    CODE_OUT_OF_MODEL,
    CODE_OVERSPEED,
    CODE_STALL,
    CODE_UNDERSPEED,
    INTEGRAL_TIME_S,
    N_OBS,
    N_TMP,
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
    OBS_OFFSET,
    OBS_SCALE,
    STATE_ARRAYS,
)
from .turbulence import N_GUST_STATE, gust_step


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
def _draw_disturbances(x, wind, noise, key, step, gust_state, gust_params, cfg, tmp):
    """This step's gust (into ``wind``, NED, at the attitude the step starts from) and sensor
    noise, from the aircraft's counter-based generator."""
    z = tmp[_TMP_NORMALS : _TMP_NORMALS + _N_TMP_NORMALS]
    standard_normals(key, step, z, _N_TMP_NORMALS)
    if cfg[_C_TURB] > 0.0:
        g = tmp[_TMP_GUST : _TMP_GUST + 3]
        gust_step(gust_state, z, gust_params, g)
        _body_to_ned(x, g, wind)
        for k in range(3):
            wind[k] += cfg[_C_WIND + k]
    if cfg[_C_NOISE] > 0.0:
        for k in range(O_FDI):
            noise[k] = cfg[_C_NOISE] * z[N_GUST_STATE + k]


@njit_noalloc
def _commands(action, prev_a, ucen, auth, table, cfg, cmd):
    """The effector commands of the clipped action (absolute, or offsets from the trim) into
    ``cmd``; returns the mean command change per channel, and keeps the action as the last."""
    du = 0.0
    for c in range(6):
        a = min(max(action[c], -1.0), 1.0)
        du += abs(a - prev_a[c])
        prev_a[c] = a
        if cfg[_C_ABS] > 0.0:
            cmd[c] = table[c, 0] + 0.5 * (a + 1.0) * (table[c, 1] - table[c, 0])
        else:
            cmd[c] = ucen[c] + a * auth[c]
    return du / 6.0


@njit_noalloc
def _reward(x, y, ref, du, cfg, terms, e):
    """The step's reward and its terms, from the tracking errors it writes into ``e``."""
    e[0] = x[X.h] - ref[0]
    e[1] = y[Y.V] - ref[1]
    e[2] = (x[X.psi] - ref[2] + math.pi) % (2.0 * math.pi) - math.pi
    e[3] = x[X.phi]
    e[4] = y[Y.beta]
    e[5] = du
    reward = 1.0
    for k in range(6):
        c = min(abs(e[k]) / cfg[_C_S + k], 1.0)
        terms[k] = -cfg[_C_W + k] * c
        reward += terms[k]
    return max(reward, 0.0)  # weights sum to <= 1; only rounding could go below 0


@njit_noalloc
def _termination(x, y, ref, fault, t_new, cfg):
    """The code of the envelope limit the step ended beyond (0: none)."""
    V = y[Y.V]
    alpha_max = cfg[_C_ALPHA_MAX]
    if fault[F_HAS_DAMAGE] != 0.0:  # ice lowers the stall angle
        alpha_max *= icing_stall_factor(fault, t_new)
    if x[X.h] <= 0.0:
        return CODE_GROUND
    if y[Y.alpha] > alpha_max or y[Y.alpha] < cfg[_C_ALPHA_MIN]:
        return CODE_STALL
    if V > cfg[_C_VMAX]:
        return CODE_OVERSPEED
    if V < cfg[_C_VMIN]:
        return CODE_UNDERSPEED
    if y[Y.nz] > cfg[_C_NZMAX] or y[Y.nz] < cfg[_C_NZMIN]:
        return CODE_LOAD_FACTOR
    if abs(x[X.phi]) > cfg[_C_PHIMAX] or abs(x[X.theta]) > cfg[_C_THMAX]:
        return CODE_ATTITUDE
    if ref[0] - x[X.h] > cfg[_C_ALTLOSS]:
        return CODE_ALTITUDE_LOSS
    return 0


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
        _draw_disturbances(x, wind, noise, key, step, gust_state, gust_params, cfg, tmp)
    cmd = tmp[0:6]
    du = _commands(action, prev_a, ucen, auth, table, cfg, cmd)
    status = advance(x, act, jam, cmd, fault, wind, t, dt, n_sub, p, pd, table, ideal, y, work)
    t_new = t + dt_ctrl
    for k in range(7):
        terms[k] = 0.0
    if status != STATUS_OK:
        for i in range(N_OBS):
            obs[i] = 0.0
        terms[6] = -cfg[_C_PEN]
        return -cfg[_C_PEN], CODE_OUT_OF_MODEL if status == STATUS_OUT_OF_MODEL else CODE_NONFINITE
    e = tmp[6:12]
    reward = _reward(x, y, ref, du, cfg, terms, e)
    for k in range(3):
        integ[k] = min(max(integ[k] + e[k] / cfg[_C_S + k] * dt_ctrl / INTEGRAL_TIME_S, -OBS_CLIP), OBS_CLIP)
    _observe(x, y, act, t_new, ref, integ, detect, table, noise, bias, obs, tmp[12 : 12 + N_OBS])
    code = _termination(x, y, ref, fault, t_new, cfg)
    if code != 0:
        terms[6] = -cfg[_C_PEN]
        return -cfg[_C_PEN], code
    return reward, 0


# the per-aircraft arrays the batched kernel reads and writes (first axis: aircraft), from the spec
Batch = collections.namedtuple("Batch", [s.name for s in STATE_ARRAYS if s.kernel])  # type: ignore[misc]
Batch.__doc__ = "The kernel's view of a task's arrays: " + "; ".join(
    f"{s.name}: {s.doc}" for s in STATE_ARRAYS if s.kernel
)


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
        b.A_TRIM[i],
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
        gust_params[b.TURB_LEVEL[i]],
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
