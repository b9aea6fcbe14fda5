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


@njit_noalloc
def eom(x, u, k1, k2, w1, w2, wind_ned, p, xdot, y, outputs=True):
    """Write the 12 state derivatives into ``xdot`` and the outputs into ``y``.

    Parameters
    ----------
    x : (12,) float64
        State [u, v, w, p, q, r, phi, theta, psi, x_N, y_E, h], SI and rad (see ``state.X``).
    u : (6,) float64
        Effector positions [dT1, dT2, de, da, dr, ih]: throttle ratios and rad.
    k1, k2 : float
        Fraction of each engine's maximum thrust still available (1 healthy, 0 failed).
    w1, w2 : float
        Windmilling fraction of each engine, in [0, 1]: the drag of a shut-down engine's
        windmilling fan is ``w C_wm A_inlet qbar`` (thesis eq. 2.32). Only an engine that
        is shutting down windmills: during a full thrust loss w = 1 - k (the thesis' spool
        down), and w = 0 for an engine that keeps running, even at reduced thrust, because
        a running engine's net thrust already accounts for its inlet's ram drag
        (``failures.engine_state`` gives w over a failure's ramp, :func:`steady_windmill`
        in steady state).
    wind_ned : (3,) float64
        Wind velocity in earth axes (north, east, down), m/s, taken as constant in space
        over the step (thesis eqs. 2.8-2.15).
    p : (n,) float64
        Packed parameters (``AircraftParams.packed()``).
    xdot : (12,) float64, out
    y : (N_OUT,) float64, out
        Outputs indexed by ``state.Y``: alpha, beta, V, qbar, Mach, load factors, ...
    outputs : bool, default True
        False leaves ``y`` untouched (RK4's later stages need only the derivatives).

    Notes
    -----
    The alpha-dot terms make the w and q equations implicit; alpha_dot is found by a
    fixed-point iteration. Its contraction factor is about qbar S cbar CLad / (2 m V^2)
    ~ 0.005 at cruise, so three passes leave an error below 1e-6 of alpha_dot.

    Damage (``damage.apply_damage`` writes it into ``p``): the body axes' origin is the
    c.g., which may sit at d = (p[P_DX_CG], p[P_DY_CG], 0) from the reference point that
    the aerodynamic and thrust data are given about. The moments about the c.g. are then
    M_cg = M_ref - d x F, F the aerodynamic plus thrust force (gravity acts at the c.g.):
    L -= dy Fz, M += dx Fz, N += dy Fx - dx Fy. An asymmetric wing adds a rolling moment
    p[P_CL_LIFT] CL. For an intact aircraft both are 0 and add exactly nothing.
    """
    uu = x[0]
    vv = x[1]
    ww = x[2]
    P_ = x[3]
    Q = x[4]
    R = x[5]
    phi = x[6]
    th = x[7]
    psi = x[8]
    h = x[11]
    dT1 = u[0]
    dT2 = u[1]
    de = u[2]
    da = u[3]
    dr = u[4]
    ih = u[5]

    m = p[P.m]
    Ixx = p[P.Ixx]
    Iyy = p[P.Iyy]
    Izz = p[P.Izz]
    Ixz = p[P.Ixz]
    S = p[P.S]
    b = p[P.b]
    cbar = p[P.cbar]

    cphi = math.cos(phi)
    sphi = math.sin(phi)
    cth = math.cos(th)
    sth = math.sin(th)
    cpsi = math.cos(psi)
    spsi = math.sin(psi)
    c11, c12, c13, c21, c22, c23, c31, c32, c33 = body_to_ned_dcm(cphi, sphi, cth, sth, cpsi, spsi)

    # air data (eqs. 2.8-2.15): wind rotated into body axes
    wbx = c11 * wind_ned[0] + c21 * wind_ned[1] + c31 * wind_ned[2]
    wby = c12 * wind_ned[0] + c22 * wind_ned[1] + c32 * wind_ned[2]
    wbz = c13 * wind_ned[0] + c23 * wind_ned[1] + c33 * wind_ned[2]
    ua = uu - wbx
    va = vv - wby
    wa = ww - wbz
    V2 = ua * ua + va * va + wa * wa
    V = math.sqrt(V2)
    uw2 = ua * ua + wa * wa
    alpha = math.atan2(wa, ua)
    beta = math.asin(min(1.0, max(-1.0, va / V)))
    ca = math.cos(alpha)
    sa = math.sin(alpha)

    _T, _p, rho, a_snd = isa_kernel(h)
    qbar = 0.5 * rho * V2
    qS = qbar * S
    sigma = rho / RHO_SL
    c2V = cbar / (2.0 * V)
    b2V = b / (2.0 * V)

    # thrust (eq. 2.28) and windmilling drag (eq. 2.32)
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
    D1 = Dwm_coef * w1
    D2 = Dwm_coef * w2
    # engine 1 at (xT, -yT, zT) points toward +y; engine 2 at (xT, +yT, zT) toward -y
    F1x = T1 * ex - D1
    F1y = T1 * ey
    F1z = T1 * ez
    F2x = T2 * ex - D2
    F2y = -T2 * ey
    F2z = T2 * ez
    FTx = F1x + F2x
    FTy = F1y + F2y
    FTz = F1z + F2z
    # moments r x F; windmilling drag acts at z = 0 (no pitching moment)
    LT = (-yT) * F1z - zT * T1 * ey + yT * F2z - zT * (-T2 * ey)
    MT = zT * (T1 * ex + T2 * ex) - xT * FTz
    NT = xT * FTy - ((-yT) * F1x + yT * F2x)

    # lateral-directional aerodynamics (stability derivatives in body axes, as the thesis)
    CY = p[P.CYb] * beta + p[P.CYda] * da + p[P.CYdr] * dr + b2V * (p[P.CYp] * P_ + p[P.CYr] * R)
    Cl = p[P.Clb] * beta + p[P.Clda] * da + p[P.Cldr] * dr + b2V * (p[P.Clp] * P_ + p[P.Clr] * R)
    Cn = p[P.Cnb] * beta + p[P.Cnda] * da + p[P.Cndr] * dr + b2V * (p[P.Cnp] * P_ + p[P.Cnr] * R)
    Fy = qS * CY + FTy

    grav_x = -G0 * sth
    grav_z = G0 * cth * cphi
    CL_static = p[P.CL0] + p[P.CLa] * alpha + p[P.CLde] * de + p[P.CLih] * ih + c2V * p[P.CLq] * Q
    Cm_static = p[P.Cm0] + p[P.Cma] * alpha + p[P.Cmde] * de + p[P.Cmih] * ih + c2V * p[P.Cmq] * Q
    ad = 0.0
    CL = CL_static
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
    Cm = Cm_static + c2V * p[P.Cmad] * ad
    vdot = P_ * ww - R * uu + G0 * cth * sphi + Fy / m

    dx = p[P_DX_CG]
    dy = p[P_DY_CG]
    # an asymmetric wing rolls with its own lift, not the tail's (the elevator, stabilizer and
    # pitch-rate terms of CL): the wing's lift coefficient is CL0 + CLa alpha
    L = qS * b * (Cl + p[P_CL_LIFT] * (p[P.CL0] + p[P.CLa] * alpha)) + LT - dy * Fz
    M = qS * cbar * Cm + MT + dx * Fz
    N = qS * b * Cn + NT + (dy * Fx - dx * Fy)
    Ixy = p[P_IXY]
    Iyz = p[P_IYZ]
    if Ixy == 0.0 and Iyz == 0.0:
        # I omega_dot = M - omega x (I omega), I = [[Ixx,0,-Ixz],[0,Iyy,0],[-Ixz,0,Izz]] (eqs. 3.29-3.33)
        hx = Ixx * P_ - Ixz * R
        hy = Iyy * Q
        hz = Izz * R - Ixz * P_
        rx = L - (Q * hz - R * hy)
        ry = M - (R * hx - P_ * hz)
        rz = N - (P_ * hy - Q * hx)
        det = Ixx * Izz - Ixz * Ixz
        pdot = (Izz * rx + Ixz * rz) / det
        qdot = ry / Iyy
        rdot = (Ixz * rx + Ixx * rz) / det
    else:
        pdot, qdot, rdot = _rates_full_tensor(P_, Q, R, L, M, N, Ixx, Iyy, Izz, Ixz, Ixy, Iyz)

    # Euler kinematics (3.34-3.36) and navigation (3.37-3.39)
    qs_rc = Q * sphi + R * cphi
    xdot[0] = udot
    xdot[1] = vdot
    xdot[2] = wdot
    xdot[3] = pdot
    xdot[4] = qdot
    xdot[5] = rdot
    xdot[6] = P_ + qs_rc * sth / cth
    xdot[7] = Q * cphi - R * sphi
    xdot[8] = qs_rc / cth
    xdot[9] = c11 * uu + c12 * vv + c13 * ww
    xdot[10] = c21 * uu + c22 * vv + c23 * ww
    xdot[11] = -(c31 * uu + c32 * vv + c33 * ww)

    if not outputs:
        return
    W = m * G0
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
    y[YI.gamma] = math.asin(min(1.0, max(-1.0, xdot[11] / Vg))) if Vg > 0.0 else 0.0
    y[YI.k1] = k1
    y[YI.k2] = k2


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
