"""Trim: Newton-Raphson (6DOF and 3DOF) and Gauss-Seidel (3DOF), thesis section 3.1.

All trims drive the accelerations of the one model (``dynamics.derivatives``) to zero.
The caller picks which of alpha, beta, phi, dT1, dT2 (or a shared dT), de, da, dr, ih and
the airspeed V are free; the rest are fixed (V at the flight condition's). A trim either
converges within the travel limits and the flight envelope or raises :class:`TrimError`
saying which variable or limit stops it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
from numba import njit

from .atmosphere import isa_kernel
from .damage import damaged_params
from .dynamics import N_OUT, eom, steady_windmill
from .failures import EngineFailure, Failure, SurfaceJam, parse_failures
from .params import AircraftParams
from .state import Ctrl

__all__ = [
    "TRIM_VARIABLES",
    "FlightCondition",
    "Recovery",
    "TrimError",
    "TrimLimitError",
    "TrimResult",
    "post_failure_setup",
    "recoverable_after",
    "recovery_after",
    "recovery_budget",
    "trim",
    "trim_elevator_jam",
    "trim_engine_out",
    "trim_for_failures",
    "trim_longitudinal",
    "trim_normal",
    "trim_rudder_jam",
]


class TrimError(RuntimeError):
    """No trim exists (within the limits) or the solver could not find it; says why."""


class TrimLimitError(TrimError):
    """The trim exists but needs ``variable`` beyond its travel; ``limit`` is the bound it crosses."""

    def __init__(self, message: str, variable: str, limit: float):
        super().__init__(message)
        self.variable = variable
        self.limit = limit


# V, the airspeed (m/s), is the flight condition's unless it is free: with no pitch effector
# left (a hydraulic loss), the speed is what balances the pitching moment
TRIM_VARIABLES = ("alpha", "beta", "phi", "dT", "dT1", "dT2", "de", "da", "dr", "ih", "V")
_CTRL_OF = {"dT1": Ctrl.dT1, "dT2": Ctrl.dT2, "de": Ctrl.de, "da": Ctrl.da, "dr": Ctrl.dr, "ih": Ctrl.ih}
_DEFAULTS = {
    "alpha": 0.05,
    "beta": 0.0,
    "phi": 0.0,
    "dT": 0.3,
    "dT1": 0.3,
    "dT2": 0.3,
    "de": 0.0,
    "da": 0.0,
    "dr": 0.0,
    "ih": 0.0,
    "V": math.nan,  # the condition's airspeed (``_layout``)
}
_ANGLES = {"alpha", "beta", "phi", "de", "da", "dr", "ih"}


@dataclasses.dataclass(frozen=True)
class FlightCondition:
    """Steady, straight flight: altitude (m), Mach or true airspeed (m/s), flight path
    angle gamma (rad) and heading psi (rad). Defaults: the thesis' 4000 m, Mach 0.5, level."""

    altitude_m: float = 4000.0
    mach: float | None = 0.5
    airspeed_m_s: float | None = None
    gamma: float = 0.0
    psi: float = 0.0

    def __post_init__(self) -> None:
        if (self.mach is None) == (self.airspeed_m_s is None):
            raise ValueError("give exactly one of mach and airspeed_m_s")
        if not -1000.0 <= self.altitude_m <= 20000.0:
            raise ValueError(f"altitude_m = {self.altitude_m!r} outside [-1000, 20000] m")
        speed = self.mach if self.mach is not None else self.airspeed_m_s
        if not (speed is not None and math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed {speed!r} must be a positive finite number")

    @property
    def airspeed(self) -> float:
        if self.airspeed_m_s is not None:
            return float(self.airspeed_m_s)
        assert self.mach is not None  # one of the two is given (checked on construction)
        return float(self.mach) * isa_kernel(self.altitude_m)[3]


@dataclasses.dataclass(frozen=True)
class TrimResult:
    """A converged trim: state ``x`` (12), effector positions ``u`` (6), the trim
    variables (SI, rad), the largest remaining acceleration (m/s^2 or rad/s^2) and the
    number of Newton iterations."""

    x: np.ndarray
    u: np.ndarray
    values: Mapping[str, float]
    free: tuple[str, ...]
    thrust_available: tuple[float, float]
    residual: float
    iterations: int
    condition: FlightCondition

    def summary_deg(self) -> dict[str, float]:
        """The trim variables with angles in degrees (keys ``*_deg``), throttles as ratios."""
        out: dict[str, float] = {}
        for name in ("dT1", "dT2"):
            out[name] = float(self.u[_CTRL_OF[name]])
        for name in ("de", "da", "dr", "ih"):
            out[f"{name}_deg"] = math.degrees(float(self.u[_CTRL_OF[name]]))
        for name in ("alpha", "beta", "phi"):
            out[f"{name}_deg"] = math.degrees(self.values[name])
        out["theta_deg"] = math.degrees(float(self.x[7]))
        return out


_VAR = {name: i for i, name in enumerate(TRIM_VARIABLES)}
_DT, _DT1, _DT2, _V = _VAR["dT"], _VAR["dT1"], _VAR["dT2"], _VAR["V"]


@njit(cache=True)
def _theta(alpha: float, beta: float, phi: float, gamma: float) -> float:
    """Pitch angle for flight path angle gamma with zero body rates (Stevens & Lewis, 3.6)."""
    a = math.cos(alpha) * math.cos(beta)
    b = math.sin(phi) * math.sin(beta) + math.cos(phi) * math.sin(alpha) * math.cos(beta)
    sg = math.sin(gamma)
    if abs(sg) < 1e-15:
        return math.atan2(b, a)
    return math.atan((a * b + sg * math.sqrt(max(a * a - sg * sg + b * b, 0.0))) / (a * a - sg * sg))


@njit(cache=True)
def _expand_into(z, base, free_idx, tie, v):
    """The trim variables (``TRIM_VARIABLES`` order) with the free ones set to z; ``tie``
    gives both throttles the shared dT."""
    v[:] = base
    for j in range(free_idx.size):
        v[free_idx[j]] = z[j]
    if tie:
        v[_DT1] = v[_DT]
        v[_DT2] = v[_DT]


@njit(cache=True)
def _assemble_into(v, V, gamma, psi, h, x, u):
    """State and effector positions of the trim variables v at airspeed V, path angle gamma,
    heading psi and altitude h."""
    alpha, beta, phi = v[0], v[1], v[2]
    x[:] = 0.0
    x[0] = V * math.cos(alpha) * math.cos(beta)
    x[1] = V * math.sin(beta)
    x[2] = V * math.sin(alpha) * math.cos(beta)
    x[6] = phi
    x[7] = _theta(alpha, beta, phi, gamma)
    x[8] = psi
    x[11] = h
    for c in range(6):  # dT1, dT2, de, da, dr, ih: the order of Ctrl
        u[c] = v[_DT1 + c]


def _layout(free: Sequence[str], fixed: Mapping[str, float], airspeed: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """The compiled solver's view of a trim problem: the base vector (defaults and the
    condition's ``airspeed``, then the fixed values), the indices of the free variables, and
    whether one dT drives both throttles."""
    base = _DEFAULT_VECTOR.copy()
    base[_V] = airspeed
    for name, value in fixed.items():
        base[_VAR[name]] = value
    key = tuple(free)
    free_idx = _FREE_INDEX.get(key)
    if free_idx is None:
        free_idx = _FREE_INDEX.setdefault(key, np.array([_VAR[n] for n in key], dtype=np.int64))
    tie = "dT" in free or ("dT" in fixed and "dT1" not in fixed and "dT2" not in fixed)
    return base, free_idx, tie


_DEFAULT_VECTOR = np.array([_DEFAULTS[n] for n in TRIM_VARIABLES])
_FREE_INDEX: dict[tuple[str, ...], np.ndarray] = {}  # free variables -> their indices (read only)


def _check_names(free: Sequence[str], fixed: Mapping[str, float]) -> None:
    for name in (*free, *fixed):
        if name not in TRIM_VARIABLES:
            raise TrimError(f"unknown trim variable {name!r}; allowed: {list(TRIM_VARIABLES)}")
    both = set(free) & set(fixed)
    if both:
        raise TrimError(f"variables {sorted(both)} are both free and fixed")
    if "dT" in free and ({"dT1", "dT2"} & (set(free) | set(fixed))):
        raise TrimError("'dT' (both throttles together) cannot be combined with 'dT1'/'dT2'")


def _check_limits(params: AircraftParams, vals: Mapping[str, float], free: Sequence[str]) -> None:
    lo, hi = params.control_min, params.control_max
    tol = 1e-9
    for name in ("dT1", "dT2", "de", "da", "dr", "ih"):
        v = vals[name]
        c = _CTRL_OF[name]
        if not lo[c] - tol <= v <= hi[c] + tol:
            scale, unit = (1.0, "") if name.startswith("dT") else (180 / math.pi, " deg")
            raise TrimLimitError(
                f"no trim within the actuator limits: {name} = {v * scale:.4g}{unit} is outside its travel "
                f"[{lo[c] * scale:.4g}, {hi[c] * scale:.4g}]{unit} (free variables: {list(free)})",
                name,
                float(lo[c] if v < lo[c] else hi[c]),
            )
    if "V" in free and not params.V_min < vals["V"] < params.V_max:
        raise TrimError(
            f"no trim inside the envelope: the airspeed that balances it, {vals['V']:.4g} m/s, is outside "
            f"({params.V_min:.4g}, {params.V_max:.4g}) m/s"
        )
    a = vals["alpha"]
    if not params.alpha_min <= a <= params.alpha_stall:
        raise TrimError(
            f"no trim inside the envelope: alpha = {math.degrees(a):.3g} deg is outside "
            f"[{math.degrees(params.alpha_min):.3g}, {math.degrees(params.alpha_stall):.3g}] deg"
        )
    if abs(vals["phi"]) > params.phi_max:
        raise TrimError(
            f"no trim inside the envelope: |phi| = {math.degrees(abs(vals['phi'])):.3g} deg exceeds "
            f"{math.degrees(params.phi_max):.3g} deg"
        )
    if abs(vals["beta"]) > math.radians(30.0):
        raise TrimError(
            f"no trim inside the envelope: |beta| = {math.degrees(abs(vals['beta'])):.3g} deg exceeds 30 deg"
        )


_EQ_6DOF = (0, 1, 2, 3, 4, 5)  # u_dot, v_dot, w_dot, p_dot, q_dot, r_dot
_EQ_3DOF = (0, 2, 4)  # u_dot, w_dot, q_dot


def _problem(params, cond, free, fixed, k) -> tuple:
    """The compiled solver's arguments for a trim problem, as one tuple: the layout
    (:func:`_layout`, whose base holds the airspeed), the flight condition (V, unused by the
    residual, gamma, psi, h, as floats so that one compiled
    signature serves every call), the engines' thrust availability and windmilling, and the
    packed aircraft data."""
    base, free_idx, tie = _layout(free, fixed, float(cond.airspeed))
    k1, k2 = float(k[0]), float(k[1])
    cond_args = (float(cond.airspeed), float(cond.gamma), float(cond.psi), float(cond.altitude_m))
    return (base, free_idx, tie, *cond_args, k1, k2, steady_windmill(k1), steady_windmill(k2), params.packed())


def _residual_fn(params, cond, free, fixed, k, eqs):
    """z -> the chosen accelerations (the Gauss-Seidel trim's model calls)."""
    prob = _problem(params, cond, free, fixed, k)
    eq = np.asarray(eqs, dtype=np.int64)
    work = _work()

    def residual(z):
        out = np.empty(eq.size)
        _residual(np.asarray(z, dtype=float), prob, eq, work, out)
        return out

    return residual


@njit(cache=True)
def _work():
    """Scratch arrays of a residual evaluation: trim variables, x, u, wind, xdot, outputs."""
    return np.empty(len(TRIM_VARIABLES)), np.empty(12), np.empty(6), np.zeros(3), np.empty(12), np.empty(N_OUT)


@njit(cache=True)
def _residual(z, prob, eq, work, out):
    """The accelerations ``eq`` of the one model (``dynamics.eom``) at the free variables z."""
    base, free_idx, tie, _, gamma, psi, h, k1, k2, w1, w2, p = prob  # the airspeed is base's (or free)
    v, x, u, wind, xdot, y = work
    _expand_into(z, base, free_idx, tie, v)
    _assemble_into(v, v[_V], gamma, psi, h, x, u)
    eom(x, u, k1, k2, w1, w2, wind, p, xdot, y)
    for i in range(eq.size):
        out[i] = xdot[eq[i]]


# outcomes of the compiled Newton solve (_newton_kernel), turned into TrimErrors by _newton
_CONVERGED, _SINGULAR, _DIVERGED, _NOT_CONVERGED = 0, 1, 2, 3


@njit(cache=True)
def _newton_kernel(prob, z0, eq, tol, max_iter):
    """Damped Newton-Raphson with a central-difference Jacobian. Returns (z, largest residual,
    iterations, outcome, index of the least effective variable (singular), residual norm that
    no step reduced (diverged))."""
    n, m = prob[1].size, eq.size
    work = _work()
    z = z0.copy()
    r, rp, rm, rn = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    J = np.empty((m, n))
    _residual(z, prob, eq, work, r)
    for it in range(1, max_iter + 1):
        for j in range(n):
            hstep = 1e-6 * max(1.0, abs(z[j]))
            zp = z.copy()
            zm = z.copy()
            zp[j] += hstep
            zm[j] -= hstep
            _residual(zp, prob, eq, work, rp)
            _residual(zm, prob, eq, work, rm)
            for i in range(m):
                J[i, j] = (rp[i] - rm[i]) / (2 * hstep)
        norm0 = np.linalg.norm(r)
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(r))):
            return z, np.max(np.abs(r)), it, _DIVERGED, -1, norm0
        if np.linalg.cond(J) > 1e12:
            return z, np.max(np.abs(r)), it, _SINGULAR, int(np.argmin(np.abs(J).sum(axis=0))), norm0
        dz = np.linalg.solve(J, -r)
        # damped step: halve until the residual norm decreases
        lam = 1.0
        reduced = False
        for _ in range(30):
            zn = z + lam * dz
            _residual(zn, prob, eq, work, rn)
            if np.all(np.isfinite(rn)) and np.linalg.norm(rn) < norm0:
                reduced = True
                break
            lam *= 0.5
        if not reduced:
            return z, np.max(np.abs(r)), it, _DIVERGED, -1, norm0
        z = zn
        r[:] = rn
        if np.max(np.abs(r)) < tol:
            return z, np.max(np.abs(r)), it, _CONVERGED, -1, 0.0
    return z, np.max(np.abs(r)), max_iter, _NOT_CONVERGED, -1, 0.0


def _newton(params, cond, free, fixed, k, z0, eqs, tol, max_iter):
    """The compiled Newton solve (a trim 0.3 -> 0.05 ms, bench_core.py; a reset trims twice), with
    its outcome turned into a TrimError that says why."""
    prob = _problem(params, cond, free, fixed, k)
    z, res, it, outcome, weak, norm0 = _newton_kernel(
        prob, np.array(z0, dtype=float), np.asarray(eqs, dtype=np.int64), float(tol), int(max_iter)
    )
    if outcome == _CONVERGED:
        return z, float(res), int(it)
    if outcome == _SINGULAR:
        raise TrimError(
            f"the free variables {list(free)} cannot balance the forces and moments: the trim "
            f"Jacobian is singular (least effective variable: {free[weak]!r})"
        )
    if outcome == _DIVERGED:
        raise TrimError(
            f"trim diverged at iteration {it}: no step along the Newton direction reduces the "
            f"residual {norm0:.3g} (free variables {list(free)})"
        )
    raise TrimError(
        f"trim did not converge in {max_iter} iterations: residual {res:.3g} "
        f"(free variables {list(free)}, last values {dict(zip(free, z.round(6), strict=True))})"
    )


def _finish(params, cond, free, fixed, k, z, res, it, check_limits) -> TrimResult:
    base, free_idx, tie = _layout(free, fixed, float(cond.airspeed))
    v = np.empty(len(TRIM_VARIABLES))
    _expand_into(np.asarray(z, dtype=float), base, free_idx, tie, v)
    vals = dict(zip(TRIM_VARIABLES, v.tolist(), strict=True))
    if check_limits:
        _check_limits(params, vals, free)
    x, u = np.empty(12), np.empty(6)
    if "V" in free:  # the speed found is the condition's
        cond = dataclasses.replace(cond, mach=None, airspeed_m_s=float(v[_V]))
    _assemble_into(v, cond.airspeed, cond.gamma, cond.psi, cond.altitude_m, x, u)
    return TrimResult(
        x=x,
        u=u,
        values={n: vals[n] for n in ("alpha", "beta", "phi")}
        | {n: vals[n] for n in ("dT1", "dT2", "de", "da", "dr", "ih")},
        free=tuple(free),
        thrust_available=(float(k[0]), float(k[1])),
        residual=res,
        iterations=it,
        condition=cond,
    )


def trim(
    params: AircraftParams,
    condition: FlightCondition | None = None,
    free: Sequence[str] = ("alpha", "ih", "dT1", "dT2", "da", "dr"),
    fixed: Mapping[str, float] | None = None,
    thrust_available: tuple[float, float] = (1.0, 1.0),
    initial: Mapping[str, float] | None = None,
    tol: float = 1e-9,
    max_iter: int = 50,
    check_limits: bool = True,
) -> TrimResult:
    """6DOF Newton-Raphson trim with a numerical (central-difference) Jacobian (thesis 3.1.3).

    Parameters
    ----------
    free : six variables to solve for, from ``TRIM_VARIABLES`` (angles in rad). ``dT``
        ties both throttles together.
    fixed : values of other variables (rad / ratio); those not named take neutral defaults
        (beta = phi = 0, surfaces 0).
    thrust_available : (k1, k2) engine thrust fractions; a shut-down engine (k = 0) also
        windmills, one still running at reduced thrust does not.
    initial : starting guesses for free variables.
    tol : convergence on the largest of the six accelerations (m/s^2, rad/s^2).

    Raises
    ------
    TrimError
        No converged trim, a singular problem, or a trim outside travel or envelope.
    """
    condition = condition or FlightCondition()
    fixed = dict(fixed or {})
    free = tuple(free)
    _check_names(free, fixed)
    if len(free) != 6:
        raise TrimError(f"a 6DOF trim needs exactly 6 free variables, got {len(free)}: {list(free)}")
    init = dict(_DEFAULTS) | {"V": condition.airspeed} | dict(initial or {})
    z0 = np.array([init[n] for n in free])
    z, res, it = _newton(params, condition, free, fixed, thrust_available, z0, _EQ_6DOF, tol, max_iter)
    return _finish(params, condition, free, fixed, thrust_available, z, res, it, check_limits)


def trim_longitudinal(
    params: AircraftParams,
    condition: FlightCondition | None = None,
    method: str = "newton",
    free: Sequence[str] = ("alpha", "dT", "ih"),
    fixed: Mapping[str, float] | None = None,
    tol: float = 1e-9,
    max_iter: int = 200,
    check_limits: bool = True,
) -> TrimResult:
    """3DOF longitudinal trim (x force, z force, pitching moment), thesis 3.1.1 and 3.1.2.

    ``method="newton"`` solves the three equations together; ``"gauss_seidel"`` cycles
    through them, solving the x force equation for the throttle, the z force equation
    for alpha and the pitching moment for the pitch effector, each by a scalar Newton
    step on the same model, until all three balance.
    """
    condition = condition or FlightCondition()
    fixed = {"de": math.radians(4.0)} | dict(fixed or {})
    free = tuple(free)
    _check_names(free, fixed)
    if len(free) != 3 or "alpha" not in free:
        raise TrimError(f"a 3DOF trim needs alpha, a throttle and a pitch effector free, got {list(free)}")
    k = (1.0, 1.0)
    z0 = np.array([(condition.airspeed if n == "V" else _DEFAULTS[n]) for n in free])
    if method == "newton":
        z, res, it = _newton(params, condition, free, fixed, k, z0, _EQ_3DOF, tol, max_iter)
    elif method == "gauss_seidel":
        z, res, it = _gauss_seidel(params, condition, free, fixed, k, z0, tol, max_iter)
    else:
        raise TrimError(f"unknown method {method!r}; allowed: 'newton', 'gauss_seidel'")
    return _finish(params, condition, free, fixed, k, z, res, it, check_limits)


def _gauss_seidel(params, cond, free, fixed, k, z, tol, max_iter):
    # equation solved by each variable: throttle <- x force, alpha <- z force, pitch <- moment
    role = {}
    for j, name in enumerate(free):
        role[j] = 2 if name == "alpha" else (0 if name.startswith("dT") else 4)
    order = sorted(role, key=lambda j: (0, 2, 4).index(role[j]))

    res_all = _residual_fn(params, cond, free, fixed, k, range(12))

    for it in range(1, max_iter + 1):
        for j in order:
            eq = role[j]
            h = 1e-6 * max(1.0, abs(z[j]))
            zp = z.copy()
            zp[j] += h
            zm = z.copy()
            zm[j] -= h
            slope = (res_all(zp)[eq] - res_all(zm)[eq]) / (2 * h)
            if slope == 0.0 or not math.isfinite(slope):
                raise TrimError(f"Gauss-Seidel: variable {free[j]!r} has no effect on its equation")
            z[j] -= res_all(z)[eq] / slope
        r = res_all(z)[list(_EQ_3DOF)]
        if not np.all(np.isfinite(r)):
            raise TrimError(f"Gauss-Seidel trim diverged at iteration {it}")
        if np.max(np.abs(r)) < tol:
            return z, float(np.max(np.abs(r))), it
    raise TrimError(f"Gauss-Seidel trim did not converge in {max_iter} iterations")


# --- the thesis set-ups (docs/aircraft.md "Trim problems") -----------------------------------

THESIS_DE = math.radians(4.0)
THESIS_IH = math.radians(-1.1)


def trim_normal(
    params: AircraftParams,
    condition: FlightCondition | None = None,
    de: float = THESIS_DE,
    symmetric: bool = False,
    initial: Mapping[str, float] | None = None,
) -> TrimResult:
    """Pre-failure cruise: de fixed, beta = phi = 0; solves alpha, ih, throttles, da, dr.
    ``initial`` warm-starts the solver (e.g. a nearby trim's ``values``)."""
    free = ("alpha", "ih", "dT", "da", "dr", "beta") if symmetric else ("alpha", "ih", "dT1", "dT2", "da", "dr")
    if symmetric:
        # beta is free only to make six unknowns; the symmetric aircraft trims at beta = 0
        return trim(params, condition, free=free, fixed={"de": de, "phi": 0.0}, initial=initial)
    return trim(params, condition, free=free, fixed={"de": de, "beta": 0.0, "phi": 0.0}, initial=initial)


def trim_engine_out(
    params: AircraftParams,
    condition: FlightCondition | None = None,
    engine: int = 1,
    setup: str = "beta0",
    ih: float = THESIS_IH,
    thrust_remaining: float = 0.0,
) -> TrimResult:
    """One engine out (thesis Table 4.1 B): ih fixed, the failed engine's throttle at 0.

    ``setup="beta0"`` holds beta = 0 with phi free (reproduces Table 4.2); ``"phi0"``
    holds phi = 0 with beta free (what the thesis text describes).
    """
    if engine not in (1, 2):
        raise TrimError(f"engine = {engine!r}: allowed 1 (left) or 2 (right)")
    dead, live = ("dT1", "dT2") if engine == 1 else ("dT2", "dT1")
    k = (thrust_remaining, 1.0) if engine == 1 else (1.0, thrust_remaining)
    if setup == "beta0":
        free, fixed = ("alpha", "de", live, "da", "dr", "phi"), {"ih": ih, dead: 0.0, "beta": 0.0}
    elif setup == "phi0":
        free, fixed = ("alpha", "de", live, "da", "dr", "beta"), {"ih": ih, dead: 0.0, "phi": 0.0}
    else:
        raise TrimError(f"setup = {setup!r}: allowed 'beta0' (phi free) or 'phi0' (beta free)")
    return trim(params, condition, free=free, fixed=fixed, thrust_available=k, initial={live: 0.6})


def trim_rudder_jam(
    params: AircraftParams,
    condition: FlightCondition | None = None,
    dr: float = math.radians(2.0),
    ih: float = THESIS_IH,
) -> TrimResult:
    """Rudder jammed (thesis Table 4.3 B): ih and dr fixed, phi = 0; beta free."""
    return trim(
        params, condition, free=("alpha", "de", "dT1", "dT2", "da", "beta"), fixed={"ih": ih, "dr": dr, "phi": 0.0}
    )


def trim_elevator_jam(
    params: AircraftParams, condition: FlightCondition | None = None, de: float = math.radians(8.0)
) -> TrimResult:
    """Elevator jammed (thesis 5.3.3): de fixed, the stabilizer and throttles take over pitch."""
    return trim(
        params, condition, free=("alpha", "ih", "dT1", "dT2", "da", "dr"), fixed={"de": de, "beta": 0.0, "phi": 0.0}
    )


def post_failure_setup(
    failures: Iterable[Failure],
    reference_u: np.ndarray,
    jam_positions: Mapping[int, float] | None = None,
    lateral: str = "auto",
    free_speed: bool = False,
) -> tuple[tuple[str, ...], dict[str, float], tuple[float, float]]:
    """Free variables, fixed values and thrust availability of the trim after ``failures``.

    Rules (generalising the thesis' set-ups): a failed engine's throttle is 0 and it
    windmills; a jammed surface is fixed at its jam angle (or at ``jam_positions[channel]``
    for a freeze); the stabilizer stays at its pre-failure setting unless the elevator is
    jammed, when it takes over pitch; all healthy throttles, aileron and rudder are free;
    phi (engine failures, as Table 4.2) or beta (otherwise, as Table 4.4) fill the six
    unknowns. ``lateral="phi"`` or ``"beta"`` picks which of the two is filled first.
    With elevator and stabilizer both jammed there is no trim at the condition's speed;
    ``free_speed`` frees the airspeed instead (the steady flight a hydraulic loss leaves).
    """
    if lateral not in ("auto", "phi", "beta"):
        raise TrimError(f"lateral = {lateral!r}: allowed 'auto', 'phi' or 'beta'")
    failures = tuple(failures)
    jam_positions = dict(jam_positions or {})
    fixed: dict[str, float] = {}
    k = [1.0, 1.0]
    engine_fail = False
    jammed: dict[str, float] = {}
    for f in failures:
        if isinstance(f, EngineFailure):
            engine_fail = True
            k[f.engine - 1] = f.thrust_remaining
            if f.thrust_remaining == 0.0:
                fixed[f"dT{f.engine}"] = 0.0
        elif isinstance(f, SurfaceJam):
            name = ("de", "da", "dr", "ih")[f.channel - Ctrl.de]
            ang = f.angle_rad if f.angle_rad is not None else jam_positions.get(f.channel)
            if ang is None:
                raise TrimError(f"{f.surface} is frozen in place but its position is unknown; pass jam_positions")
            jammed[name] = ang
    fixed.update(jammed)
    free: list[str] = ["alpha"]
    if "de" not in jammed:
        free.append("de")
        if "ih" not in jammed:
            fixed["ih"] = float(reference_u[Ctrl.ih])
    elif "ih" not in jammed:
        free.append("ih")
    elif free_speed:  # no pitch effector: the speed balances the pitching moment
        free.append("V")
    else:
        raise TrimError("elevator and stabilizer are both jammed: no pitch effector is left to trim with")
    free += [n for n in ("dT1", "dT2") if n not in fixed]
    free += [n for n in ("da", "dr") if n not in jammed]
    phi_first = engine_fail if lateral == "auto" else lateral == "phi"
    for n in ("phi", "beta") if phi_first else ("beta", "phi"):
        if len(free) < 6:
            free.append(n)
        else:
            fixed[n] = 0.0
    if len(free) < 6:
        raise TrimError(
            f"not enough healthy effectors to trim after {[f.kind for f in failures]}: only {free} remain free"
        )
    return tuple(free[:6]), fixed, (k[0], k[1])


_SURFACE_DERIVATIVES = {
    "elevator": ("CLde", "CDde", "Cmde"),
    "aileron": ("CYda", "Clda", "Cnda"),
    "rudder": ("CYdr", "Cldr", "Cndr"),
    "stabilizer": ("CLih", "CDih", "Cmih"),
}


def recoverable_after(
    params: AircraftParams, condition: FlightCondition | None, failures, pre_failure: TrimResult
) -> tuple[bool, str]:
    """Whether a post-failure trim exists within the limits after ``failures`` strike the
    cruise ``pre_failure`` (a surface frozen in place is taken where that trim holds it);
    ``(True, "")`` or ``(False, the solver's reason)``. Damage is trimmed on the damaged
    aircraft, fully developed (``damage.damaged_params``); a surface with no effectiveness
    left is trimmed as one frozen where it was."""
    failures = parse_failures(failures)
    if not failures:
        return True, ""
    params, failures, freeze = post_failure_model(params, failures, pre_failure)
    try:
        trim_for_failures(params, condition, failures, pre_failure.u, freeze, pre_failure.values)
    except TrimError as exc:
        return False, str(exc)
    return True, ""


@dataclasses.dataclass(frozen=True)
class Recovery:
    """Whether steady flight exists after a failure, and where.

    ``recoverable``: a steady flight exists within the limits somewhere the aircraft can
    still reach (any airspeed of the envelope, level or descending no steeper than the
    altitude left allows, banked and sideslipping where needed). ``trimmable_at_condition``
    is the stricter old meaning: such a flight exists at the pre-failure speed, level. The
    steady flight found (SI, rad) is ``airspeed_m_s``, ``gamma``, ``phi`` and ``beta``; where
    none exists, ``reason`` says why (the trim solver's reason at the pre-failure condition
    and the region searched)."""

    recoverable: bool
    trimmable_at_condition: bool
    reason: str = ""
    airspeed_m_s: float | None = None
    gamma: float | None = None
    phi: float | None = None
    beta: float | None = None
    #: the post-failure trim found, on the damaged aircraft (None if none)
    trim: TrimResult | None = dataclasses.field(default=None, compare=False, repr=False)

    def trim_deg(self) -> dict[str, float] | None:
        """The steady flight found, rounded, angles in degrees (as suites store it); None if none."""
        if not self.recoverable:
            return None
        assert self.airspeed_m_s is not None and self.gamma is not None  # set with recoverable
        assert self.phi is not None and self.beta is not None
        return {
            "airspeed_m_s": round(self.airspeed_m_s, 2),
            "gamma_deg": round(math.degrees(self.gamma), 3),
            "phi_deg": round(math.degrees(self.phi), 3),
            "beta_deg": round(math.degrees(self.beta), 3),
        }


#: speeds of the recovery search: this many steps across the open speed envelope
RECOVERY_SPEEDS = 12
#: flight-path angles of the recovery search: level, then this many steps down to the steepest
RECOVERY_DESCENTS = 3


def recovery_budget(
    episode_s: float, onset_s: float, altitude_m: float, max_altitude_loss_m: float | None
) -> tuple[float, float]:
    """What is left of an episode after its failure's onset, s, and the altitude the aircraft
    may lose in it, m (to the altitude-loss limit, or the ground without one): the steepest
    descent :func:`recovery_after` counts as recovered."""
    loss = altitude_m if max_altitude_loss_m is None else min(max_altitude_loss_m, altitude_m)
    return max(episode_s - min(onset_s, episode_s), 0.0), loss


def recovery_after(
    params: AircraftParams,
    condition: FlightCondition,
    failures,
    pre_failure: TrimResult,
    time_left_s: float,
    altitude_budget_m: float,
) -> Recovery:
    """Whether a steady flight exists after ``failures`` strike the cruise ``pre_failure``
    (:class:`Recovery`), at the pre-failure condition or anywhere the aircraft can reach.

    The search tries the pre-failure condition first, then speeds across the open envelope
    (``V_min``, ``V_max``) from the nearest outwards, each level and then descending, down
    to the flight-path angle that loses ``altitude_budget_m`` in ``time_left_s`` (an episode's
    altitude-loss limit over what is left of it). Each is a post-failure trim with
    :func:`trim_for_failures`' rules: bank, sideslip and saturated effectors where needed.
    It is trimmed at the pre-failure altitude; a descent of at most ``altitude_budget_m``
    changes the air density by a few per cent. The first steady flight found is returned."""
    failures = parse_failures(failures)
    if not failures:
        return Recovery(True, True, "", condition.airspeed, condition.gamma, 0.0, 0.0, pre_failure)
    params, failures, freeze = post_failure_model(params, failures, pre_failure)
    setups = [failures]
    surfaces = {f.surface for f in failures if isinstance(f, SurfaceJam)}
    if not surfaces & {"elevator", "stabilizer"}:  # a pilot retrims the stabilizer when the elevator is weak
        setups.append((*failures, SurfaceJam("elevator", angle_rad=float(pre_failure.u[Ctrl.de]))))

    pitchless = {"elevator", "stabilizer"} <= surfaces
    v0, alpha0 = condition.airspeed, pre_failure.values["alpha"]
    grid = np.linspace(params.V_min, params.V_max, RECOVERY_SPEEDS + 2)[1:-1]
    speeds = [v0, *sorted(grid, key=lambda v: abs(v - v0))]

    def attempts():
        """(condition, failures, free speed, initial guess) of each trim, the condition's own first."""
        yield condition, failures, False, pre_failure.values
        for v in speeds:
            sin_min = min(1.0, max(altitude_budget_m, 0.0) / (v * max(time_left_s, 1e-9)))
            guess = dict(pre_failure.values) | {"alpha": alpha0 * (v0 / v) ** 2}
            for gamma in np.linspace(0.0, -math.asin(sin_min), RECOVERY_DESCENTS + 1):
                cond = dataclasses.replace(condition, mach=None, airspeed_m_s=float(v), gamma=float(gamma))
                for k, fs in enumerate(setups):
                    if v == v0 and gamma == 0.0 and k == 0 and not pitchless:
                        continue  # the condition's own trim, tried first
                    yield cond, fs, pitchless, guess

    at_condition = ""
    for n, (cond, fs, free_speed, initial) in enumerate(attempts()):
        try:
            tr = trim_for_failures(params, cond, fs, pre_failure.u, freeze, initial, free_speed=free_speed)
        except TrimError as exc:
            at_condition = at_condition or str(exc)
            continue
        speed = tr.condition.airspeed  # the speed searched, or with no pitch effector the one found
        return Recovery(True, n == 0, "", speed, cond.gamma, tr.values["phi"], tr.values["beta"], tr)
    gamma_steepest = -math.asin(min(1.0, max(altitude_budget_m, 0.0) / (params.V_min * max(time_left_s, 1e-9))))
    return Recovery(
        False,
        False,
        f"no steady flight at {params.V_min:.0f}-{params.V_max:.0f} m/s, level down to "
        f"{math.degrees(gamma_steepest):.2g} deg ({altitude_budget_m:.0f} m in {time_left_s:.0f} s); "
        f"at the pre-failure condition: {at_condition}",
    )


def post_failure_model(params: AircraftParams, failures, pre_failure: TrimResult):
    """The damaged aircraft fully developed, the failures with every powerless surface
    added as one frozen in place, and where the frozen surfaces stand (pre_failure's trim)."""
    params = damaged_params(params, failures)
    jammed = {f.surface for f in failures if isinstance(f, SurfaceJam)}
    powerless = tuple(  # no force or moment left to trim with (effectiveness 0, the whole fin lost)
        SurfaceJam(surface, 0.0)
        for surface, names in _SURFACE_DERIVATIVES.items()
        if surface not in jammed and all(getattr(params, n) == 0.0 for n in names)
    )
    failures += powerless
    freeze = {
        f.channel: float(pre_failure.u[f.channel])
        for f in failures
        if isinstance(f, SurfaceJam) and f.angle_rad is None
    }
    return params, failures, freeze


def trim_for_failures(
    params: AircraftParams,
    condition: FlightCondition | None,
    failures,
    reference_u: np.ndarray,
    jam_positions: Mapping[int, float] | None = None,
    initial: Mapping[str, float] | None = None,
    free_speed: bool = False,
) -> TrimResult:
    """Post-failure trim for any failure set, with :func:`post_failure_setup`'s rules
    (``free_speed``: the airspeed is free where no pitch effector is left).

    If the preferred lateral set-up (phi free for engine failures, beta free otherwise)
    has no trim within the limits, the other is tried; and when an effector runs out of
    travel, it is held at its limit with both beta and phi free (a rudder jam beyond
    about 3 deg saturates one throttle at idle and is flown banked and sideslipping).
    Raises :class:`TrimError` with every reason if none exists.
    """
    failures = parse_failures(failures)
    init = {"dT1": 0.45, "dT2": 0.45} | dict(initial or {})
    engine_fail = any(isinstance(f, EngineFailure) for f in failures)
    setups = [post_failure_setup(failures, reference_u, jam_positions, free_speed=free_speed)]
    other = post_failure_setup(failures, reference_u, jam_positions, "beta" if engine_fail else "phi", free_speed)
    if other != setups[0]:
        setups.append(other)
    reasons = []
    lateral_order = ("phi", "beta") if engine_fail else ("beta", "phi")
    for free, fixed, k in setups:
        try:
            return trim(params, condition, free=free, fixed=fixed, thrust_available=k, initial=init)
        except TrimLimitError as exc:
            reasons.append(str(exc))
            saturated = _saturated_retry(params, condition, free, fixed, k, init, exc, lateral_order, reasons)
            if saturated is not None:
                return saturated
        except TrimError as exc:
            reasons.append(str(exc))
    raise TrimError("; ".join(reasons))


def _saturated_retry(
    params, condition, free, fixed, k, init, exc: TrimLimitError, lateral_order, reasons: list[str]
) -> TrimResult | None:
    """Hold the effector that ran out of travel at its limit and free a lateral variable
    in its place (what a feedback controller does when, say, one throttle saturates at
    idle after a large rudder jam, or the failed engine's throttle at full after a partial
    thrust loss). The lateral variables beta and phi are freed in ``lateral_order`` until
    six unknowns stand again; each candidate set-up is tried. None if none has a trim."""
    if exc.variable not in free:
        return None
    base = [n for n in free if n != exc.variable]  # five unknowns are left
    for lateral in (n for n in lateral_order if n not in base):
        free2 = (*base, lateral)
        fixed2 = {n: v for n, v in fixed.items() if n != lateral} | {exc.variable: exc.limit}
        fixed2.update({n: 0.0 for n in ("beta", "phi") if n not in free2 and n not in fixed2})
        try:
            return trim(params, condition, free=free2, fixed=fixed2, thrust_available=k, initial=init)
        except TrimError as exc2:
            reasons.append(f"with {exc.variable} held at its limit and {lateral} free: {exc2}")
    return None
