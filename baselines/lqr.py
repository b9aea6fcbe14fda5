"""``lqr``: switched multivariable optimal control (thesis 5.2-5.3).

Before the failure, a discrete LQR designed on the numerical linearization of the
nominal model at the pre-failure trim. On detection (the thesis' "switched hybrid
system", switched by "a sensor reading indicating a thrust loss"), the controller
switches to gains designed at the post-failure trim of the identified failure, with
the failed effector's column removed from B, so the healthy effectors take over.

Design model (per design point), discretised with a zero-order hold at the decision
step: the rigid-body states (u, v, w, p, q, r, phi, theta, psi, h), the first-order
lags of the healthy effectors (unless the env's actuators are ideal), and integrators
of the altitude, airspeed and heading errors, so that all three return to their
references. Each lag's time constant is that of :func:`effective_lags`, so the design
respects the rate limits (the stabilizer's 1 deg/s above all). Weights by Bryson's
rule (Bryson & Ho 1975): Q_ii = 1 / (allowed deviation)^2, R_jj = 1 / (allowed effector
motion)^2, the allowed values in :data:`ALLOWED`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy.linalg import LinAlgError, expm, solve_discrete_are

from fault_aircraft_env.linearize import linearize
from fault_aircraft_env.state import CONTROL_LABELS
from fault_aircraft_env.trim import TrimError, trim_for_failures

from .base import ClassicalPolicy, Decoded, EpisodeContext, PolicyError

__all__ = [
    "ALLOWED",
    "LQRDesign",
    "LQRPolicy",
    "SoftStabilizerLQRPolicy",
    "allowed_for",
    "check_stabilizer_restraint",
    "design_lqr",
    "effective_lags",
    "relaxed_pitch",
]

_RIGID = (0, 1, 2, 3, 4, 5, 6, 7, 8, 11)  # u v w p q r phi theta psi h

# Bryson's rule: allowed deviations of states (SI, rad) and effector motions
ALLOWED: dict[str, Any] = {
    "state": np.array(
        [
            2.0,
            2.0,
            2.0,
            math.radians(3),
            math.radians(3),
            math.radians(3),
            math.radians(3),
            math.radians(3),
            math.radians(2),
            5.0,
        ]
    ),
    "integral": np.array([20.0, 4.0, math.radians(2.0)]),  # m s, m, rad s
    "effector": np.array([0.1, 0.1, math.radians(3), math.radians(5), math.radians(5), math.radians(1)]),
}


def integrator_rows(x_trim: np.ndarray) -> np.ndarray:
    """(3, 10) map from the rigid-state deviation to the rates of the altitude, airspeed
    (dV = x . dx / V) and heading error integrators."""
    Cz = np.zeros((3, len(_RIGID)))
    Cz[0, _RIGID.index(11)] = 1.0
    Cz[1, 0:3] = x_trim[:3] / float(np.linalg.norm(x_trim[:3]))
    Cz[2, _RIGID.index(8)] = 1.0
    return Cz


def effective_lags(table: np.ndarray, allowed: dict | None = None) -> np.ndarray:
    """Per-effector design time constant: the actuator lag, or the time the rate limit
    needs for the allowed motion, whichever is longer. A design that took the
    stabilizer's 0.1 s lag at face value drove it against its 1 deg/s rate limit into a
    slow pitch oscillation after elevator jams."""
    allowed = ALLOWED if allowed is None else allowed
    return np.maximum(table[:, 3], allowed["effector"] / table[:, 2])


def relaxed_pitch(allowed: dict, factor: float) -> dict:
    """Allowed deviations with the pitch-loop ones (q, theta, h and its integral) widened
    by ``factor``: without the elevator, the 1 deg/s stabilizer cannot hold the tight
    loop, and a design that tries makes a rate-limited pitch oscillation."""
    out = {k: np.array(v, dtype=float) for k, v in allowed.items()}
    out["state"][[4, 7, 9]] *= factor  # q, theta, h in the rigid-state order
    out["integral"][0] *= factor
    return out


def allowed_for(allowed: dict, healthy, slow_pitch_relax: float, stabilizer_restraint: float) -> dict:
    """The allowed deviations of a design with the ``healthy`` effectors: without the elevator
    pitch is left to the rate-limited stabilizer and the throttles, so the pitch loop is
    relaxed and the stabilizer's motion restrained."""
    if 2 in healthy:
        return allowed
    out = relaxed_pitch(allowed, slow_pitch_relax)
    out["effector"][5] /= stabilizer_restraint
    return out


def check_stabilizer_restraint(value: Any) -> float:
    """``value`` as a ``stabilizer_restraint`` factor (a finite number >= 1), or ValueError naming it."""
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 1.0):
        raise ValueError(f"stabilizer_restraint = {value!r}: allowed is a finite number >= 1")
    return float(value)


@dataclasses.dataclass
class LQRDesign:
    """Gains about a trim: ``cmd = u0 - K [x_rigid - x0_rigid, u_act - u0 (healthy, if lagged), z]``."""

    K: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    healthy: np.ndarray  # indices of the effectors the design uses
    lagged: bool
    closed_loop_poles: np.ndarray  # continuous-equivalent (log of the discrete poles / dt)
    allowed_integral: np.ndarray  # the integral deviations the design allows (anti-windup scale)
    # the discrete design model and its weights: xi+ = Ad xi + Bd v, cost xi' Q xi + v' R v, and
    # the Riccati solution S (the infinite-horizon cost-to-go, MPC's terminal cost)
    Ad: np.ndarray | None = None
    Bd: np.ndarray | None = None
    Q: np.ndarray | None = None
    R: np.ndarray | None = None
    S: np.ndarray | None = None

    def padded_gain(self) -> np.ndarray:
        """K on all six effectors, (6, 19), acting on [x_rigid - x0 (10), u_act - u0 (all 6), z (3)]:
        zero rows for the effectors the design does not use, zero columns for positions it does
        not feed back. The batch law uses it; the zeros add nothing to the products."""
        n_r = len(_RIGID)
        Kp = np.zeros((6, n_r + 6 + 3))
        h = self.healthy
        Kp[h, :n_r] = self.K[:, :n_r]
        if self.lagged:
            Kp[np.ix_(h, n_r + h)] = self.K[:, n_r : n_r + h.size]
        Kp[h, n_r + 6 :] = self.K[:, -3:]
        return Kp


def design_lqr(params, trim, healthy, dt: float, lags: np.ndarray | None, allowed: dict | None = None) -> LQRDesign:
    """Discrete LQR with integral action at ``trim`` for the ``healthy`` effector indices.

    Raises
    ------
    PolicyError
        If the design is uncontrollable or singular with these effectors, naming them.
    """
    allowed = ALLOWED if allowed is None else allowed
    healthy = np.asarray(healthy, dtype=int)
    lm = linearize(params, trim)
    A = lm.A[np.ix_(_RIGID, _RIGID)]
    B = lm.B[np.ix_(_RIGID, healthy)]
    n, m = A.shape[0], len(healthy)
    Cz = integrator_rows(trim.x)
    lagged = lags is not None
    if lagged:
        tau = np.asarray(lags)[healthy]
        Aa = np.zeros((n + m + 3, n + m + 3))
        Aa[:n, :n] = A
        Aa[:n, n : n + m] = B
        Aa[n : n + m, n : n + m] = np.diag(-1.0 / tau)
        Aa[n + m :, :n] = Cz
        Ba = np.zeros((n + m + 3, m))
        Ba[n : n + m, :] = np.diag(1.0 / tau)
        q = np.concatenate([1 / allowed["state"] ** 2, np.full(m, 1e-6), 1 / allowed["integral"] ** 2])
    else:
        Aa = np.zeros((n + 3, n + 3))
        Aa[:n, :n] = A
        Aa[n:, :n] = Cz
        Ba = np.vstack([B, np.zeros((3, m))])
        q = np.concatenate([1 / allowed["state"] ** 2, 1 / allowed["integral"] ** 2])
    R = np.diag(1 / allowed["effector"][healthy] ** 2)
    # zero-order-hold discretisation
    N = Aa.shape[0]
    M = np.zeros((N + m, N + m))
    M[:N, :N] = Aa
    M[:N, N:] = Ba
    E = expm(M * dt)
    Ad, Bd = E[:N, :N], E[:N, N:]
    names = [CONTROL_LABELS[j] for j in healthy]
    # controllability matrix [B, AB, ..., A^(N-1) B]
    blocks = [Bd]
    for _ in range(N - 1):
        blocks.append(Ad @ blocks[-1])
    ctrb_rank = np.linalg.matrix_rank(np.hstack(blocks), tol=1e-9 * np.abs(Bd).max())
    if ctrb_rank < N - 1:  # heading and position integrate; one near-uncontrollable direction is tolerated
        raise PolicyError(f"LQR design uncontrollable with effectors {names}: controllability rank {ctrb_rank} < {N}")
    # scipy's DARE solver, the one python-control's dlqr calls without slycot; called directly
    # because importing python-control (scipy.signal, matplotlib.pyplot) was a large share of
    # `evaluate.py --policy lqr` (benchmarks/bench_evaluate.py times the import). tests/test_baselines.py
    # checks the gains against control.dlqr.
    Q = np.diag(q)
    try:
        S = solve_discrete_are(Ad, Bd, Q, R)
        K = np.linalg.solve(R + Bd.T @ S @ Bd, Bd.T @ S @ Ad)
    except (LinAlgError, ValueError) as exc:  # no stabilising solution, or a singular problem
        raise PolicyError(f"LQR design failed with effectors {names}: {str(exc).strip()}") from None
    E_cl = np.linalg.eigvals(Ad - Bd @ K)
    poles = np.log(np.asarray(E_cl, dtype=complex)) / dt
    return LQRDesign(
        K=np.asarray(K),
        x0=trim.x.copy(),
        u0=trim.u.copy(),
        healthy=healthy,
        lagged=lagged,
        closed_loop_poles=poles,
        allowed_integral=np.asarray(allowed["integral"], float),
        Ad=Ad,
        Bd=Bd,
        Q=Q,
        R=R,
        S=S,
    )


class LQRPolicy(ClassicalPolicy):
    """``lqr``: switched LQR (see the module docstring).

    Reads the physical state from the observation (``baselines.base.decode``), keeps its
    own error integrators, and uses the env's fault-detection signal to switch. A
    detected engine is designed for as a full loss; a detected surface as jammed at its
    observed position. If no post-failure trim exists, it designs about the pre-failure
    trim without the failed effector and notes this in ``diagnostics[i]["lqr"]``.
    """

    name = "lqr"

    #: default of ``stabilizer_restraint``: the thesis design, the stabilizer weighted as always
    STABILIZER_RESTRAINT = 1.0

    def __init__(
        self,
        config,
        params,
        allowed: dict | None = None,
        integrator_limit: float = 5.0,
        slow_pitch_relax: float = 2.0,
        stabilizer_restraint: float | None = None,
    ):
        super().__init__(config, params)
        self.allowed = ALLOWED if allowed is None else allowed
        self.slow_pitch_relax = float(slow_pitch_relax)
        # without the elevator, the stabilizer's allowed motion (Bryson's R) is divided by this
        self.stabilizer_restraint = check_stabilizer_restraint(
            self.STABILIZER_RESTRAINT if stabilizer_restraint is None else stabilizer_restraint
        )
        self.lags = None if config.ideal_actuators else effective_lags(self.table, self.allowed)
        self.integrator_limit = integrator_limit  # anti-windup, in units of the allowed integral
        self._cache: dict[Any, LQRDesign] = {}

    def _design(self, trim, healthy) -> LQRDesign:
        key = (tuple(np.round(trim.x, 9)), tuple(np.round(trim.u, 9)), tuple(healthy), trim.thrust_available)
        if key not in self._cache:
            if len(self._cache) > 256:
                self._cache.clear()
            allowed = allowed_for(self.allowed, healthy, self.slow_pitch_relax, self.stabilizer_restraint)
            self._cache[key] = design_lqr(self.params, trim, healthy, self.dt, self.lags, allowed)
        return self._cache[key]

    def _resize(self, n: int) -> None:
        super()._resize(n)
        self._K = np.zeros((n, 6, len(_RIGID) + 9))
        self._x0 = np.zeros((n, len(_RIGID)))
        self._u0 = np.zeros((n, 6))
        self._lim = np.zeros((n, 3))
        self._z = np.zeros((n, 3))

    def _use(self, ctx: EpisodeContext, des: LQRDesign) -> None:
        i = ctx.index
        ctx.extra["design"] = des
        self._K[i] = des.padded_gain()
        self._x0[i] = des.x0[list(_RIGID)]
        self._u0[i] = des.u0
        self._lim[i] = self.integrator_limit * des.allowed_integral

    def on_start(self, ctx: EpisodeContext, d: Decoded) -> None:
        self._use(ctx, self._design(ctx.trim, np.arange(6)))
        self._z[ctx.index] = 0.0

    def on_detection(self, ctx: EpisodeContext, d: Decoded, diag: dict) -> None:
        failures = self.identified_failures(ctx, d)
        healthy = np.flatnonzero(~ctx.detected)
        try:
            post = trim_for_failures(self.params, ctx.condition, failures, ctx.trim.u, initial=ctx.trim.values)
            diag["lqr"] = "switched to the post-failure design"
        except TrimError as exc:
            post = ctx.trim
            diag["lqr"] = f"no post-failure trim ({exc}); designed about the pre-failure trim"
        post = dataclasses.replace(post, x=post.x.copy())
        post.x[8] = 0.0  # heading is tracked as an error
        self._use(ctx, self._design(post, healthy))

    def _integrators(self) -> np.ndarray:
        return np.divide(self._z, self._lim, out=np.zeros_like(self._z), where=self._lim > 0)

    def command_batch(self, D) -> np.ndarray:
        """The gain matrices times the batch of states: cmd = u0 - K [dx, u_act - u0, z]."""
        dx = D.x[:, list(_RIGID)] - self._x0
        dx[:, 8] = D.psi_err  # heading relative to the reference (the trim flies along it)
        dx[:, 9] = D.h_err
        v = np.concatenate([dx, D.positions - self._u0, self._z], axis=1)
        cmd = self._u0 - np.einsum("nij,nj->ni", self._K, v)
        # integrate the errors (rectangular, at the decision rate), with anti-windup
        err = np.stack([D.h_err, D.V_err, D.psi_err], axis=1)
        self._z = np.clip(self._z + err * self.dt, -self._lim, self._lim)
        return cmd


class SoftStabilizerLQRPolicy(LQRPolicy):
    """``lqr_soft_stab``: :class:`LQRPolicy` whose post-elevator-jam design lets the stabilizer
    move 30 times less (Bryson's allowed motion 1/30 deg instead of 1 deg); everything else,
    the pre-failure design included, is ``lqr``'s.

    The stabilizer (1 deg/s) is the only pitch surface left after an elevator jam. In ``lqr``'s
    design it keeps chasing the pitch and altitude errors; under the hard suite's turbulence
    and sensor noise ``lqr`` stalls or overloads after 9 of the hard suite's 15 single
    elevator jams, which the open-loop ``trim`` flies. Restrained, the stabilizer moves less
    for the same errors and the throttles and the integrators do more of the slow work. The
    factor 30 was chosen on the ``validation_hard`` suite (``scripts/stabilizer_restraint.py``:
    1, 3, 10, 30 and 100 tried); docs/baselines.md, "The hard suite", gives the figures. It is not
    the thesis design, which is why ``lqr`` keeps the thesis' weights.
    """

    name = "lqr_soft_stab"
    STABILIZER_RESTRAINT = 30.0
