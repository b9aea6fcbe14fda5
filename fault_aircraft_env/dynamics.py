"""The nonlinear 6DOF equations of motion: the one model of the aircraft.

``eom`` is a pure compiled function of the state, the effector positions, the thrust
still available in each engine, the wind and the packed parameters. Trim,
linearization, simulation, the env and the batched env all call it. It knows nothing
about failures schedules, actuators, envs or controllers.

References: thesis eqs. 2.1-2.35 (forces, moments, thrust, windmilling drag),
3.26-3.39 (rigid body, kinematics, navigation); docs/aircraft.md "Equations".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .atmosphere import G0, RHO_SL, isa_kernel
from .jit import njit_noalloc
from .params import (
    P_CL_LIFT,
    P_DX_CG,
    P_DY_CG,
    P_IXY,
    P_IYZ,
    P_THRUST_EX,
    P_THRUST_EY,
    P_THRUST_EZ,
    AircraftParams,
)
from .params import ParamIndex as P
from .state import N_OUT
from .state import Y as YI

__all__ = ["N_OUT", "derivatives", "eom", "steady_windmill"]

_ALPHA_DOT_PASSES = 3  # fixed-point passes; each shrinks the error ~200x (see eom)


def steady_windmill(k: float) -> float:
    """Windmilling fraction of an engine in steady state with thrust availability ``k``:
    1 for a shut-down engine (k = 0), else 0 (a running engine does not windmill; see ``eom``)."""
    return 1.0 if k == 0.0 else 0.0


@njit(cache=True, inline="always")
def body_to_ned_dcm(cphi, sphi, cth, sth, cpsi, spsi):
    """Direction cosines body -> NED (c11 .. c33, rows N, E, D) from the Euler angles'
    cosines and sines (3-2-1 sequence)."""
    return (
        cth * cpsi,
        sphi * sth * cpsi - cphi * spsi,
        cphi * sth * cpsi + sphi * spsi,
        cth * spsi,
        sphi * sth * spsi + cphi * cpsi,
        cphi * sth * spsi - sphi * cpsi,
        -sth,
        sphi * cth,
        cphi * cth,
    )


@njit(cache=True, inline="always")
def _rates_full_tensor(P_, Q, R, L, M, N, Ixx, Iyy, Izz, Ixz, Ixy, Iyz):
    """omega_dot from I omega_dot = M - omega x (I omega) with the whole inertia tensor
    I = [[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]] (an asymmetric aircraft,
    after Bacon and Gregory, NASA TM-2007-214879), solved by its adjugate."""
    hx = Ixx * P_ - Ixy * Q - Ixz * R
    hy = -Ixy * P_ + Iyy * Q - Iyz * R
    hz = -Ixz * P_ - Iyz * Q + Izz * R
    rx = L - (Q * hz - R * hy)
    ry = M - (R * hx - P_ * hz)
    rz = N - (P_ * hy - Q * hx)
    # the adjugate of the symmetric I: its cofactors
    a11 = Iyy * Izz - Iyz * Iyz
    a12 = Ixy * Izz + Ixz * Iyz
    a13 = Ixy * Iyz + Ixz * Iyy
    a22 = Ixx * Izz - Ixz * Ixz
    a23 = Ixx * Iyz + Ixy * Ixz
    a33 = Ixx * Iyy - Ixy * Ixy
    det = Ixx * a11 - Ixy * a12 - Ixz * a13
    return (
        (a11 * rx + a12 * ry + a13 * rz) / det,
        (a12 * rx + a22 * ry + a23 * rz) / det,
        (a13 * rx + a23 * ry + a33 * rz) / det,
    )


@njit(cache=True, inline="always")
def _air_data(uu, vv, ww, wind_ned, c11, c12, c13, c21, c22, c23, c31, c32, c33):
    """The wind in body axes and the air-relative velocity, speed, alpha and beta (eqs. 2.8-2.15)."""
    wbx = c11 * wind_ned[0] + c21 * wind_ned[1] + c31 * wind_ned[2]
    wby = c12 * wind_ned[0] + c22 * wind_ned[1] + c32 * wind_ned[2]
    wbz = c13 * wind_ned[0] + c23 * wind_ned[1] + c33 * wind_ned[2]
    ua = uu - wbx
    va = vv - wby
    wa = ww - wbz
    V2 = ua * ua + va * va + wa * wa
    V = math.sqrt(V2)
    alpha = math.atan2(wa, ua)
    beta = math.asin(min(1.0, max(-1.0, va / V)))
    return wbx, wby, wbz, ua, wa, V2, V, alpha, beta


@njit(cache=True, inline="always")
def _thrust(p, sigma, qbar, dT1, dT2, k1, k2, w1, w2):
    """The engines' forces and moments about the reference point: thrust (eq. 2.28) and
    windmilling drag (eq. 2.32). Engine 1 at (xT, -yT, zT) points toward +y, engine 2 at
    (xT, +yT, zT) toward -y; the windmilling drag acts at z = 0 (no pitching moment)."""
    Tmax = p[P.Tmax_SL] * sigma
    T1 = Tmax * dT1 * k1
    T2 = Tmax * dT2 * k2
    ex = p[P_THRUST_EX]
    ey = p[P_THRUST_EY]
    ez = p[P_THRUST_EZ]
    xT = p[P.xT]
    yT = p[P.yT]
    zT = p[P.zT]
    Dwm_coef = p[P.C_wm] * p[P.A_inlet] * qbar
    F1x = T1 * ex - Dwm_coef * w1
    F1z = T1 * ez
    F2x = T2 * ex - Dwm_coef * w2
    F2z = T2 * ez
    FTx = F1x + F2x
    FTy = T1 * ey + (-T2 * ey)
    FTz = F1z + F2z
    LT = (-yT) * F1z - zT * T1 * ey + yT * F2z - zT * (-T2 * ey)
    MT = zT * (T1 * ex + T2 * ex) - xT * FTz
    NT = xT * FTy - ((-yT) * F1x + yT * F2x)
    return FTx, FTy, FTz, LT, MT, NT


@njit(cache=True, inline="always")
def _longitudinal(
    p, uu, vv, ww, P_, Q, R, alpha, ca, sa, qS, c2V, de, ih, FTx, FTz, grav_x, grav_z, ua, wa, wbx, wby, wbz
):
    """X and Z forces, u_dot, w_dot, alpha_dot and the pitching-moment coefficient. The
    alpha-dot terms make the w and q equations implicit; alpha_dot is found by a fixed-point
    iteration. Its contraction factor is about qbar S cbar CLad / (2 m V^2) ~ 0.005 at cruise,
    so three passes leave an error below 1e-6 of alpha_dot."""
    m = p[P.m]
    uw2 = ua * ua + wa * wa
    CL_static = p[P.CL0] + p[P.CLa] * alpha + p[P.CLde] * de + p[P.CLih] * ih + c2V * p[P.CLq] * Q
    Cm_static = p[P.Cm0] + p[P.Cma] * alpha + p[P.Cmde] * de + p[P.Cmih] * ih + c2V * p[P.Cmq] * Q
    ad = 0.0
    Fx = 0.0
    Fz = 0.0
    udot = 0.0
    wdot = 0.0
    for _ in range(_ALPHA_DOT_PASSES):
        CL = CL_static + c2V * p[P.CLad] * ad
        CD = p[P.CD0] + p[P.K_polar] * CL * CL
        Fx = qS * (CL * sa - CD * ca) + FTx
        Fz = qS * (-CL * ca - CD * sa) + FTz
        udot = R * vv - Q * ww + grav_x + Fx / m
        wdot = Q * uu - P_ * vv + grav_z + Fz / m
        # air-relative accelerations: d/dt(wind_body) = -omega x wind_body
        ua_dot = udot + (Q * wbz - R * wby)
        wa_dot = wdot + (P_ * wby - Q * wbx)
        ad = (ua * wa_dot - wa * ua_dot) / uw2
    return Fx, Fz, udot, wdot, ad, Cm_static + c2V * p[P.Cmad] * ad


@njit(cache=True, inline="always")
def _angular_accelerations(p, P_, Q, R, L, M, N):
    """I omega_dot = M - omega x (I omega) (eqs. 3.29-3.33); a symmetric aircraft's tensor
    [[Ixx, 0, -Ixz], [0, Iyy, 0], [-Ixz, 0, Izz]] in closed form, a damaged one's whole."""
    Ixx = p[P.Ixx]
    Iyy = p[P.Iyy]
    Izz = p[P.Izz]
    Ixz = p[P.Ixz]
    Ixy = p[P_IXY]
    Iyz = p[P_IYZ]
    if Ixy != 0.0 or Iyz != 0.0:
        return _rates_full_tensor(P_, Q, R, L, M, N, Ixx, Iyy, Izz, Ixz, Ixy, Iyz)
    hx = Ixx * P_ - Ixz * R
    hy = Iyy * Q
    hz = Izz * R - Ixz * P_
    rx = L - (Q * hz - R * hy)
    ry = M - (R * hx - P_ * hz)
    rz = N - (P_ * hy - Q * hx)
    det = Ixx * Izz - Ixz * Ixz
    return (Izz * rx + Ixz * rz) / det, ry / Iyy, (Ixz * rx + Ixx * rz) / det


@njit(cache=True, inline="always")
def _outputs(y, p, alpha, beta, V, qbar, a_snd, Fx, Fy, Fz, ad, uu, vv, ww, hdot, k1, k2):
    """The outputs ``state.Y`` indexes: air data, load factors, alpha_dot, flight path, thrust left."""
    W = p[P.m] * G0
    y[YI.alpha] = alpha
    y[YI.beta] = beta
    y[YI.V] = V
    y[YI.qbar] = qbar
    y[YI.mach] = V / a_snd
    y[YI.nx] = Fx / W
    y[YI.ny] = Fy / W
    y[YI.nz] = -Fz / W
    y[YI.alpha_dot] = ad
    Vg = math.sqrt(uu * uu + vv * vv + ww * ww)
    y[YI.gamma] = math.asin(min(1.0, max(-1.0, hdot / Vg))) if Vg > 0.0 else 0.0
    y[YI.k1] = k1
    y[YI.k2] = k2


@njit_noalloc
def eom(x, u, k1, k2, w1, w2, wind_ned, p, xdot, y, outputs=True):
    """Write the 12 state derivatives into ``xdot`` and the outputs into ``y``.

    ``x``: the state [u, v, w, p, q, r, phi, theta, psi, x_N, y_E, h], SI and rad
    (``state.X``). ``u``: the effector positions [dT1, dT2, de, da, dr, ih], throttle ratios
    and rad. ``k1, k2``: each engine's share of its maximum thrust still available (1
    healthy, 0 failed). ``w1, w2``: each engine's windmilling fraction in [0, 1], its drag
    ``w C_wm A_inlet qbar`` (thesis eq. 2.32): only an engine shutting down windmills, with
    w = 1 - k over its spool-down, and w = 0 for one that keeps running at any thrust, whose
    net thrust already holds its ram drag (``failures.engine_state``, :func:`steady_windmill`).
    ``wind_ned``: the wind in earth axes, m/s, constant over the step. ``p``: the packed
    parameters (``AircraftParams.packed()``). ``y``: the outputs (``state.Y``); ``outputs``
    False leaves it untouched (RK4's later stages need only the derivatives). Damage
    (``damage.apply_damage`` writes it into ``p``): the body axes' origin is the c.g., which may
    sit at d = (p[P_DX_CG], p[P_DY_CG], 0) from the reference point of the aerodynamic and
    thrust data, so M_cg = M_ref - d x F with F the aerodynamic plus thrust force: L -= dy Fz,
    M += dx Fz, N += dy Fx - dx Fy. An asymmetric wing rolls with its own lift, p[P_CL_LIFT]
    times the wing's CL0 + CLa alpha (not the tail's). Intact, both add exactly nothing.
    """
    uu, vv, ww, P_, Q, R, phi, th, psi, h = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[11]
    dT1, dT2, de, da, dr, ih = u[0], u[1], u[2], u[3], u[4], u[5]
    m, S, b, cbar = p[P.m], p[P.S], p[P.b], p[P.cbar]
    cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th)
    c11, c12, c13, c21, c22, c23, c31, c32, c33 = body_to_ned_dcm(cphi, sphi, cth, sth, math.cos(psi), math.sin(psi))
    wbx, wby, wbz, ua, wa, V2, V, alpha, beta = _air_data(
        uu, vv, ww, wind_ned, c11, c12, c13, c21, c22, c23, c31, c32, c33
    )
    ca, sa = math.cos(alpha), math.sin(alpha)
    _T, _p, rho, a_snd = isa_kernel(h)
    qbar = 0.5 * rho * V2
    qS = qbar * S
    c2V, b2V = cbar / (2.0 * V), b / (2.0 * V)
    FTx, FTy, FTz, LT, MT, NT = _thrust(p, rho / RHO_SL, qbar, dT1, dT2, k1, k2, w1, w2)
    # lateral-directional aerodynamics (stability derivatives in body axes, as the thesis)
    CY = p[P.CYb] * beta + p[P.CYda] * da + p[P.CYdr] * dr + b2V * (p[P.CYp] * P_ + p[P.CYr] * R)
    Cl = p[P.Clb] * beta + p[P.Clda] * da + p[P.Cldr] * dr + b2V * (p[P.Clp] * P_ + p[P.Clr] * R)
    Cn = p[P.Cnb] * beta + p[P.Cnda] * da + p[P.Cndr] * dr + b2V * (p[P.Cnp] * P_ + p[P.Cnr] * R)
    Fy = qS * CY + FTy
    Fx, Fz, udot, wdot, ad, Cm = _longitudinal(
        p,
        uu,
        vv,
        ww,
        P_,
        Q,
        R,
        alpha,
        ca,
        sa,
        qS,
        c2V,
        de,
        ih,
        FTx,
        FTz,
        -G0 * sth,
        G0 * cth * cphi,
        ua,
        wa,
        wbx,
        wby,
        wbz,
    )
    vdot = P_ * ww - R * uu + G0 * cth * sphi + Fy / m
    dx, dy = p[P_DX_CG], p[P_DY_CG]
    L = qS * b * (Cl + p[P_CL_LIFT] * (p[P.CL0] + p[P.CLa] * alpha)) + LT - dy * Fz
    M = qS * cbar * Cm + MT + dx * Fz
    N = qS * b * Cn + NT + (dy * Fx - dx * Fy)
    pdot, qdot, rdot = _angular_accelerations(p, P_, Q, R, L, M, N)
    # Euler kinematics (3.34-3.36) and navigation (3.37-3.39)
    qs_rc = Q * sphi + R * cphi
    xdot[0], xdot[1], xdot[2], xdot[3], xdot[4], xdot[5] = udot, vdot, wdot, pdot, qdot, rdot
    xdot[6], xdot[7], xdot[8] = P_ + qs_rc * sth / cth, Q * cphi - R * sphi, qs_rc / cth
    xdot[9] = c11 * uu + c12 * vv + c13 * ww
    xdot[10] = c21 * uu + c22 * vv + c23 * ww
    xdot[11] = -(c31 * uu + c32 * vv + c33 * ww)
    if outputs:
        _outputs(y, p, alpha, beta, V, qbar, a_snd, Fx, Fy, Fz, ad, uu, vv, ww, xdot[11], k1, k2)


def derivatives(
    x: np.ndarray,
    u: np.ndarray,
    params: AircraftParams,
    thrust_available: tuple[float, float] | np.ndarray = (1.0, 1.0),
    wind_ned: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0),
    with_outputs: bool = False,
    windmill: tuple[float, float] | None = None,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """State derivatives ``f(x, u, params)`` of the 6DOF model (Python face of :func:`eom`).

    Parameters
    ----------
    x : (12,) state, see ``state.X``.
    u : (6,) effector positions [dT1, dT2, de, da, dr, ih] (ratio, rad).
    params : aircraft parameters.
    thrust_available : (k1, k2), fraction of each engine's thrust still available.
    wind_ned : wind in earth axes, m/s.
    with_outputs : also return the outputs indexed by ``state.Y``.
    windmill : (w1, w2) windmilling fractions; default: the steady state of
        ``thrust_available`` (``failures.steady_windmill``: a shut-down engine, k = 0, windmills).
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    u = np.ascontiguousarray(u, dtype=np.float64)
    if x.shape != (12,) or u.shape != (6,):
        raise ValueError(f"x must have shape (12,) and u shape (6,), got {x.shape} and {u.shape}")
    xdot = np.empty(12)
    y = np.empty(N_OUT)
    k1, k2 = float(thrust_available[0]), float(thrust_available[1])
    w1, w2 = (steady_windmill(k1), steady_windmill(k2)) if windmill is None else map(float, windmill)
    eom(
        x,
        u,
        k1,
        k2,
        w1,
        w2,
        np.ascontiguousarray(wind_ned, dtype=np.float64),
        params.packed(),
        xdot,
        y,
    )
    return (xdot, y) if with_outputs else xdot
