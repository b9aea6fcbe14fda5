"""Linear models around a trim (thesis 5.1): numerical Jacobians of the one model, and
the algebraic small-perturbation model built from dimensional stability derivatives.

The numerical model linearizes ``dynamics.derivatives`` by central differences
(thesis eq. 5.31). The algebraic model follows Roskam (2001) / the thesis eqs.
5.9-5.20: stability axes, dimensional derivatives X_u, Z_alpha, M_q, ... (Table 2.3).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit

from .atmosphere import G0, RHO_SL
from .dynamics import N_OUT, derivatives, eom, steady_windmill
from .params import AircraftParams
from .trim import TrimResult

__all__ = [
    "LAT_STATES",
    "LON_STATES",
    "LinearModel",
    "dimensional_derivatives",
    "linearize",
    "modes",
    "sdc_matrix",
    "small_perturbation_model",
    "to_stability_axes",
]

LON_STATES = (0, 2, 4, 7)  # u, w, q, theta
LAT_STATES = (1, 3, 5, 6)  # v, p, r, phi
LON_CONTROLS = (0, 1, 2, 5)  # dT1, dT2, de, ih
LAT_CONTROLS = (0, 1, 3, 4)  # dT1, dT2, da, dr


@dataclasses.dataclass(frozen=True)
class LinearModel:
    """x_dot = A dx + B du around ``x0, u0`` (full 12 states, 6 controls)."""

    A: np.ndarray
    B: np.ndarray
    x0: np.ndarray
    u0: np.ndarray

    def sub(self, states, controls) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) restricted to the given state and control indices."""
        s, c = np.asarray(states), np.asarray(controls)
        return self.A[np.ix_(s, s)], self.B[np.ix_(s, c)]

    @property
    def longitudinal(self) -> tuple[np.ndarray, np.ndarray]:
        """States (u, w, q, theta), controls (dT1, dT2, de, ih)."""
        return self.sub(LON_STATES, LON_CONTROLS)

    @property
    def lateral(self) -> tuple[np.ndarray, np.ndarray]:
        """States (v, p, r, phi), controls (dT1, dT2, da, dr)."""
        return self.sub(LAT_STATES, LAT_CONTROLS)


def linearize(
    params: AircraftParams,
    x0: np.ndarray | TrimResult,
    u0: np.ndarray | None = None,
    thrust_available: tuple[float, float] = (1.0, 1.0),
    rel_step: float = 1e-6,
) -> LinearModel:
    """Numerical Jacobians A = df/dx, B = df/du by central differences (thesis 5.1.2).

    ``x0`` may be a :class:`TrimResult`, whose state, controls and thrust availability are used.
    """
    if isinstance(x0, TrimResult):
        trim = x0
        x0, u0, thrust_available = trim.x, trim.u, trim.thrust_available
    x0 = np.asarray(x0, dtype=float)
    u0 = np.asarray(u0, dtype=float)

    all_x, all_u = np.arange(12), np.arange(6)
    A = _jacobian(params, x0, u0, thrust_available, all_x, all_x, False, rel_step)
    B = _jacobian(params, x0, u0, thrust_available, all_x, all_u, True, rel_step)
    return LinearModel(A=A, B=B, x0=x0, u0=u0)


def to_stability_axes(A: np.ndarray, B: np.ndarray, alpha: float, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Rotate a body-axis longitudinal (u, w, q, theta) or lateral (v, p, r, phi) model
    into stability axes by the trim angle of attack."""
    c, s = math.cos(alpha), math.sin(alpha)
    T = np.eye(4)
    if kind == "lon":  # (u_s, w_s) = R (u, w)
        T[0, 0], T[0, 1], T[1, 0], T[1, 1] = c, s, -s, c
    elif kind == "lat":  # (p_s, r_s) = R (p, r)
        T[1, 1], T[1, 2], T[2, 1], T[2, 2] = c, s, -s, c
    else:
        raise ValueError(f"kind = {kind!r}: allowed 'lon' or 'lat'")
    Ti = np.linalg.inv(T)
    return T @ A @ Ti, T @ B


def dimensional_derivatives(
    params: AircraftParams, qbar: float, U1: float, CL1: float | None = None, CD1: float | None = None
) -> dict[str, float]:
    """Dimensional stability derivatives (Roskam 2001, Part VII; thesis Table 2.3).

    Forces per unit mass (m/s^2 per rad, or m/s per rad/s), moments per unit inertia
    (1/s^2 per rad, 1/s per rad/s). ``CL1``, ``CD1`` default to the data file's
    reference values (Table 2.2). Speed derivatives use CDu = CLu = Cmu = 0 (the model's
    coefficients do not depend on Mach) and thrust independent of speed.
    """
    p = params
    CL1 = p.CL1 if CL1 is None else CL1
    CD1 = p.CD1 if CD1 is None else CD1
    qS = qbar * p.S
    c2U = p.cbar / (2 * U1)
    b2U = p.b / (2 * U1)
    m, Iyy, Ixx, Izz = p.m, p.Iyy, p.Ixx, p.Izz
    return {
        "X_u": -qS * 2 * CD1 / (m * U1),
        "X_alpha": -qS * (p.CDa - CL1) / m,
        "X_de": -qS * p.CDde / m,
        "X_ih": -qS * p.CDih / m,
        "Z_u": -qS * 2 * CL1 / (m * U1),
        "Z_alpha": -qS * (p.CLa + CD1) / m,
        "Z_alphadot": -qS * p.CLad * c2U / m,
        "Z_q": -qS * p.CLq * c2U / m,
        "Z_de": -qS * p.CLde / m,
        "Z_ih": -qS * p.CLih / m,
        "M_u": 0.0,
        "M_alpha": qS * p.cbar * p.Cma / Iyy,
        "M_alphadot": qS * p.cbar * p.Cmad * c2U / Iyy,
        "M_q": qS * p.cbar * p.Cmq * c2U / Iyy,
        "M_de": qS * p.cbar * p.Cmde / Iyy,
        "M_ih": qS * p.cbar * p.Cmih / Iyy,
        "Y_beta": qS * p.CYb / m,
        "Y_p": qS * p.CYp * b2U / m,
        "Y_r": qS * p.CYr * b2U / m,
        "Y_da": qS * p.CYda / m,
        "Y_dr": qS * p.CYdr / m,
        "L_beta": qS * p.b * p.Clb / Ixx,
        "L_p": qS * p.b * p.Clp * b2U / Ixx,
        "L_r": qS * p.b * p.Clr * b2U / Ixx,
        "L_da": qS * p.b * p.Clda / Ixx,
        "L_dr": qS * p.b * p.Cldr / Ixx,
        "N_beta": qS * p.b * p.Cnb / Izz,
        "N_p": qS * p.b * p.Cnp * b2U / Izz,
        "N_r": qS * p.b * p.Cnr * b2U / Izz,
        "N_da": qS * p.b * p.Cnda / Izz,
        "N_dr": qS * p.b * p.Cndr / Izz,
    }


def _thrust_partials(p: AircraftParams, qbar: float, V: float, alpha1: float, available) -> tuple[list[float], ...]:
    """Each throttle's partial derivatives of the specific forces X, Z, Y and of the angular
    accelerations from M, N, L (engine 1 at y = -yT pushes +x and +y: yaw x Fy - y Fx, roll -z Fy)."""
    sigma = (qbar / (0.5 * V**2)) / RHO_SL
    Tmax = p.Tmax_SL * sigma
    ct, st = math.cos(p.toe_in), math.sin(p.toe_in)
    ca, sa = math.cos(alpha1), math.sin(alpha1)
    k1, k2 = available
    T = (Tmax * k1, Tmax * k2)
    XT = [T[0] * ct * ca / p.m, T[1] * ct * ca / p.m]
    ZT = [-T[0] * ct * sa / p.m, -T[1] * ct * sa / p.m]
    MT = [T[0] * ct * p.zT / p.Iyy, T[1] * ct * p.zT / p.Iyy]
    YT = [T[0] * st / p.m, -T[1] * st / p.m]
    NT = [T[0] * (p.yT * ct + p.xT * st) / p.Izz, -T[1] * (p.yT * ct + p.xT * st) / p.Izz]
    LT = [-p.zT * T[0] * st / p.Ixx, p.zT * T[1] * st / p.Ixx]
    return XT, ZT, MT, YT, NT, LT


def small_perturbation_model(params: AircraftParams, trim: TrimResult) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Algebraic small-perturbation model (thesis eqs. 5.9-5.20, Roskam 2001).

    Returns ``{"lon": (A, B), "lat": (A, B)}`` with longitudinal states (u, w, q, theta),
    controls (dT1, dT2, de, ih) and lateral states (v, p, r, phi), controls
    (dT1, dT2, da, dr).

    The longitudinal model is in stability axes (level flight, theta1 = 0). The lateral
    model is in body axes, because the model applies the stability derivatives to body
    rates (as the thesis does), so body axes are where its derivatives are exact.
    The drag derivatives follow the parabolic polar (CD_x = 2 K CL1 CL_x, which gives
    the X_q, X_alphadot and X_de terms that the thesis notes as its "minor differences
    in terms related to angle of attack and pitch rate"), the alpha-dot terms are kept
    (eq. 5.13), and Ixz = 0 as the lateral model (5.20) assumes. Throttle columns are the
    partial derivatives of the thrust forces and moments.
    """
    p = params
    _, y = derivatives(trim.x, trim.u, params, trim.thrust_available, with_outputs=True)
    V, qbar, alpha1 = y[2], y[3], y[0]
    qS = qbar * p.S
    CL1 = p.CL0 + p.CLa * alpha1 + p.CLde * trim.u[2] + p.CLih * trim.u[5]
    CD1 = p.CD0 + p.K_polar * CL1**2
    d = dimensional_derivatives(params, qbar, V, CL1=CL1, CD1=CD1)
    kcl = 2 * p.K_polar * CL1  # dCD/dCL of the polar
    c2U = p.cbar / (2 * V)
    d["X_alpha"] = -qS * (kcl * p.CLa - CL1) / p.m
    d["X_q"] = -qS * kcl * p.CLq * c2U / p.m
    d["X_alphadot"] = -qS * kcl * p.CLad * c2U / p.m
    d["X_de"] = -qS * kcl * p.CLde / p.m
    d["X_ih"] = -qS * kcl * p.CLih / p.m
    g = G0
    XT, ZT, MT, YT, NT, LT = _thrust_partials(p, qbar, V, alpha1, trim.thrust_available)
    # the thrust line's pitching moment leaves a trim aerodynamic Cm1 != 0, hence M_u
    Cm1 = -(MT[0] * trim.u[0] + MT[1] * trim.u[1]) * p.Iyy / (qS * p.cbar)
    d["M_u"] = qS * p.cbar * 2 * Cm1 / (p.Iyy * V)

    # longitudinal, stability axes: w = V alpha; (1 - Z_wdot) w_dot = ...; M_wdot w_dot feeds q_dot
    Zwd, Xwd, Mwd = d["Z_alphadot"] / V, d["X_alphadot"] / V, d["M_alphadot"] / V
    A_w = np.array([d["Z_u"], d["Z_alpha"] / V, V + d["Z_q"], 0.0]) / (1.0 - Zwd)
    B_w = np.array([ZT[0], ZT[1], d["Z_de"], d["Z_ih"]]) / (1.0 - Zwd)
    A_lon = np.zeros((4, 4))
    B_lon = np.zeros((4, 4))
    A_lon[1], B_lon[1] = A_w, B_w
    A_lon[0] = np.array([d["X_u"], d["X_alpha"] / V, d["X_q"], -g]) + Xwd * A_w
    B_lon[0] = np.array([XT[0], XT[1], d["X_de"], d["X_ih"]]) + Xwd * B_w
    A_lon[2] = np.array([d["M_u"], d["M_alpha"] / V, d["M_q"], 0.0]) + Mwd * A_w
    B_lon[2] = np.array([MT[0], MT[1], d["M_de"], d["M_ih"]]) + Mwd * B_w
    A_lon[3] = [0.0, 0.0, 1.0, 0.0]

    # lateral, body axes: v_dot = Y/m + p W1 - r U1 + g cos(theta1) phi
    th1 = float(trim.x[7])
    U1b, W1 = float(trim.x[0]), float(trim.x[2])
    A_lat = np.array(
        [
            [d["Y_beta"] / V, W1 + d["Y_p"], -U1b + d["Y_r"], g * math.cos(th1)],
            [d["L_beta"] / V, d["L_p"], d["L_r"], 0.0],
            [d["N_beta"] / V, d["N_p"], d["N_r"], 0.0],
            [0.0, 1.0, math.tan(th1), 0.0],
        ]
    )
    B_lat = np.array(
        [
            [YT[0], YT[1], d["Y_da"], d["Y_dr"]],
            [LT[0], LT[1], d["L_da"], d["L_dr"]],
            [NT[0], NT[1], d["N_da"], d["N_dr"]],
            [0.0, 0.0, 0.0, 0.0],
        ]
    )
    return {"lon": (A_lon, B_lon), "lat": (A_lat, B_lat)}


def modes(model: LinearModel) -> dict[str, dict[str, float]]:
    """Short period, phugoid, Dutch roll (wn rad/s, zeta), roll and spiral (time constant s;
    negative for an unstable spiral) from the longitudinal and lateral subsystems."""
    A_lon, _ = model.longitudinal
    A_lat, _ = model.lateral
    out: dict[str, dict[str, float]] = {}
    lon = np.linalg.eigvals(A_lon)
    osc = sorted([e for e in lon if e.imag > 0], key=lambda e: abs(e))
    if len(osc) == 2:
        for name, e in zip(("phugoid", "short_period"), osc, strict=True):
            wn = abs(e)
            out[name] = {"wn": float(wn), "zeta": float(-e.real / wn), "period_s": float(2 * math.pi / e.imag)}
    lat = np.linalg.eigvals(A_lat)
    dr = [e for e in lat if e.imag > 1e-9]
    real = sorted([e.real for e in lat if abs(e.imag) <= 1e-9], key=abs)
    if dr:
        e = dr[0]
        out["dutch_roll"] = {
            "wn": float(abs(e)),
            "zeta": float(-e.real / abs(e)),
            "period_s": float(2 * math.pi / e.imag),
        }
    if len(real) == 2:
        out["spiral"] = {"time_constant_s": float(-1.0 / real[0]), "eigenvalue": float(real[0])}
        out["roll"] = {"time_constant_s": float(-1.0 / real[1]), "eigenvalue": float(real[1])}
    return out


@njit(cache=True)
def _fd_jacobian(x, u, k1, k2, w1, w2, wind, p, rows, cols, wrt_u, rel_step, J):
    """Central-difference Jacobian of eom: rows of f against the columns of x (or of u,
    if ``wrt_u``), step ``rel_step * max(1, |z|)``; written into ``J``."""
    fp = np.empty(12)
    fm = np.empty(12)
    y = np.empty(N_OUT)
    xx = x.copy()
    uu = u.copy()
    z = uu if wrt_u else xx
    for j in range(cols.size):
        c = cols[j]
        z0 = z[c]
        h = rel_step * max(1.0, abs(z0))
        z[c] = z0 + h
        eom(xx, uu, k1, k2, w1, w2, wind, p, fp, y)
        z[c] = z0 - h
        eom(xx, uu, k1, k2, w1, w2, wind, p, fm, y)
        z[c] = z0
        for i in range(rows.size):
            J[i, j] = (fp[rows[i]] - fm[rows[i]]) / (2.0 * h)


def _model_args(params, thrust_available) -> tuple:
    """The arguments after (x, u) that the compiled Jacobians pass on to ``eom``: thrust
    availabilities, their steady windmilling fractions, still air, the packed parameters."""
    k1, k2 = float(thrust_available[0]), float(thrust_available[1])
    return k1, k2, steady_windmill(k1), steady_windmill(k2), np.zeros(3), params.packed()


def _jacobian(params, x, u, thrust_available, rows, cols, wrt_u: bool, rel_step: float = 1e-6) -> np.ndarray:
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    J = np.empty((rows.size, cols.size))
    _fd_jacobian(
        np.ascontiguousarray(x, dtype=float),
        np.ascontiguousarray(u, dtype=float),
        *_model_args(params, thrust_available),
        rows,
        cols,
        wrt_u,
        rel_step,
        J,
    )
    return J


_GL2 = (0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0))  # Gauss-Legendre nodes on [0, 1]
_U_COLS = np.arange(6, dtype=np.int64)


@njit(cache=True)
def _sdc(x_e, x, u, k1, k2, w1, w2, wind, p, idx, rel_step, A, B):
    """``sdc_matrix``'s arithmetic in one compiled call (SDRE makes it at every step)."""
    J = np.empty((idx.size, idx.size))
    for s in _GL2:
        xs = x_e + s * (x - x_e)
        _fd_jacobian(xs, u, k1, k2, w1, w2, wind, p, idx, idx, False, rel_step, J)
        A += 0.5 * J
    _fd_jacobian(x, u, k1, k2, w1, w2, wind, p, idx, _U_COLS, True, rel_step, B)


def sdc_matrix(
    params: AircraftParams,
    x_e: np.ndarray,
    x: np.ndarray,
    u: np.ndarray,
    states,
    thrust_available: tuple[float, float] = (1.0, 1.0),
) -> tuple[np.ndarray, np.ndarray]:
    """State-dependent coefficient form f(x, u) - f(x_e, u) = A(x) (x - x_e), and B(x).

    A(x) is the mean-value Jacobian, the integral over s in [0, 1] of df/dx at
    x_e + s (x - x_e), taken with two-point Gauss-Legendre quadrature (exact for f
    quadratic along the path). It is an exact SDC parameterisation as the quadrature
    error vanishes (Cimen 2008, "State-dependent Riccati equation control: a survey",
    on the non-uniqueness of SDC forms), and equals the Jacobian at x_e. B(x) = df/du at x.
    ``states`` selects the rows and columns (indices into the 12-state vector).
    """
    idx = np.asarray(states, dtype=np.int64)
    A = np.zeros((idx.size, idx.size))
    B = np.empty((idx.size, 6))
    _sdc(
        np.ascontiguousarray(x_e, dtype=float),
        np.ascontiguousarray(x, dtype=float),
        np.ascontiguousarray(u, dtype=float),
        *_model_args(params, thrust_available),
        idx,
        1e-6,
        A,
        B,
    )
    return A, B
