"""``sdre``: state-dependent Riccati equation control with pseudo-inverse control
allocation (thesis chapter 6, whose text breaks off before its equations; this follows
Cloutier 1997, "State-dependent Riccati equation techniques: an overview", ACC, and
Cimen 2008, "State-dependent Riccati equation (SDRE) control: a survey", IFAC).

At each decision step:

1. the nonlinear model about the target trim (pre- or post-failure, as for ``lqr``) is
   put in state-dependent coefficient form, f(x) - f(x_e) = A(x)(x - x_e), with the
   exact mean-value factorisation of ``linearize.sdc_matrix``, augmented with the
   altitude, airspeed and heading error integrators;
2. the continuous algebraic Riccati equation A(x)'P + P A(x) - P Bv R^-1 Bv' P + Q = 0
   is solved (python-control ``care``, slycot where installed) for *virtual* controls v,
   the demanded axial, roll, pitch and yaw accelerations (Bv selects u_dot, p_dot,
   q_dot, r_dot), giving v = -R^-1 Bv' P [x - x_e; z];
3. a weighted, redistributed pseudo-inverse (``baselines.allocation``) maps v onto the
   healthy effectors through their state-dependent effectiveness B(x) (rows u_dot,
   p_dot, q_dot, r_dot of df/du), within travel and per-step rate limits. After a
   rudder jam this is where the yaw demand passes to differential thrust and aileron.

Effectors are not instantaneous: the stabilizer moves at 1 deg/s and the engines spool
with a 1.5 s lag, and an SDRE that ignored this drove the stabilizer-only pitch loop
(elevator jam) into a growing oscillation. So unless the env's actuators are ideal, each
virtual axis is modelled as a first-order lag, with the time constant of its dominant
healthy effector, max(lag, allowed motion / rate limit) (the "virtual actuator" of the
allocation literature); the achieved accelerations, B(x) (positions - trim), are
measured from the observed effector positions and are part of the state.

Q is the LQR's Bryson weighting; R weights each virtual axis by the acceleration the
LQR's allowed effector motion produces on it. ``riccati_every`` > 1 solves the
Riccati equation every that many steps and holds the gain in between.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import scipy.linalg

from fault_aircraft_env.linearize import linearize, sdc_matrix
from fault_aircraft_env.trim import TrimError, trim_for_failures

from .allocation import redistributed_pseudo_inverse
from .base import ClassicalPolicy, Decoded, EpisodeContext, PolicyError
from .lqr import _RIGID, ALLOWED, effective_lags, integrator_rows, relaxed_pitch

__all__ = ["SDREPolicy", "riccati"]

_VIRTUAL_ROWS = (0, 3, 4, 5)  # u_dot, p_dot, q_dot, r_dot (indices into the 12-state derivative)
_ROLL_ROW = 3
_RIGID_IDX = np.array(_RIGID)
_AILERON = 3


def virtual_rows(healthy) -> tuple[int, ...]:
    """The virtual axes for a set of healthy effectors. Roll is one only while the aileron
    works: the rudder's direct rolling moment (Cl_dr > 0) is reversed within a Dutch-roll
    period by the dihedral effect of the sideslip it makes (steady state: beta = -Cn_dr/Cn_beta dr,
    net Cl = (Cl_beta beta + Cl_dr dr), about -0.21 dr against +0.045 dr direct). An allocation that
    asked the rudder for roll acceleration rolled the aircraft the wrong way and lost every
    aileron jam; without the aileron, roll is flown through yaw and sideslip, which the
    Riccati design sees in A(x)."""
    return _VIRTUAL_ROWS if _AILERON in set(np.asarray(healthy).tolist()) else (0, 4, 5)


def _lyapunov(F: np.ndarray, C: np.ndarray) -> np.ndarray:
    """X with F X + X F' = C: the Bartels-Stewart method as scipy's ``solve_continuous_lyapunov``
    (real Schur form, then LAPACK ``trsyl``), called without its input checks, which
    cost as much as the solve at SDRE's 17 states."""
    T, Z = scipy.linalg.schur(F, check_finite=False)
    Y, scale, info = scipy.linalg.lapack.dtrsyl(T, T, Z.T @ C @ Z, tranb="T")
    if info < 0:
        raise ValueError(f"trsyl: argument {-info} is invalid")
    return Z @ (Y / scale) @ Z.T  # info 1: eigenvalues close to -each other, perturbed (as scipy)


def riccati(A, B, Q, R, P0=None, rtol: float = 1e-8, max_iter: int = 8):
    """The stabilising solution P of A'P + P A - P B R^-1 B' P + Q = 0, or None if none exists.

    SDRE solves this at every step for an A(x) that moves little between steps, so the last
    solution ``P0`` starts a Newton-Kleinman iteration (Kleinman 1968, "On an iterative
    technique for Riccati equation computations", IEEE TAC 13(1)): each iteration is one
    Lyapunov equation, (A - B K)'P + P (A - B K) = -(Q + K'R K) with K = R^-1 B'P, and
    the iteration converges quadratically from any stabilising K, so once an iteration
    changes P by less than sqrt(``rtol``) relative, the error left is about ``rtol``: it
    stops there. (Measured on a rudder-jam episode at 20 Hz: the first iteration changes P
    by 7e-5 relative at the median, the second by 6e-9, so the error after an iteration is
    about 1-10 times the square of its change; ``rtol`` 1e-8 leaves gains right to about
    1e-7 with one or two Lyapunov solves per step, about 0.1 ms each, against 2-3 ms for the
    Schur method on the 17-state SDRE design.) Without ``P0``, or if K(P0) does not
    stabilise A, or if the iteration does not converge, the Schur-method solver
    (python-control ``care``) answers.
    """
    if P0 is not None and P0.shape == A.shape:
        P = P0
        for _ in range(max_iter):
            K = np.linalg.solve(R, B.T @ P)
            Ak = A - B @ K
            P_new = _lyapunov(Ak.T, -(Q + K.T @ R @ K))
            P_new = 0.5 * (P_new + P_new.T)
            if P is P0:
                # with Q + K'RK > 0 the solution is positive definite exactly when A - B K is
                # Hurwitz (Lyapunov): a Cholesky factor is the stability test of the start
                try:
                    np.linalg.cholesky(P_new)
                except np.linalg.LinAlgError:
                    break  # K(P0) does not stabilise the new A: no Newton start
            done = np.linalg.norm(P_new - P) <= math.sqrt(rtol) * np.linalg.norm(P_new)
            P = P_new
            if done:
                return P
    import control  # only here: its import costs about 1 s (scipy.signal, matplotlib.pyplot)

    try:
        P, _poles, _K = control.care(A, B, Q, R)
    except Exception:  # no stabilising solution
        return None
    return np.asarray(P)


class SDREPolicy(ClassicalPolicy):
    """``sdre`` (see the module docstring). Same information as ``lqr``: the observation
    and the fault-detection signal."""

    name = "sdre"

    def __init__(
        self,
        config,
        params,
        allowed: dict | None = None,
        riccati_every: int = 1,
        integrator_limit: float = 5.0,
        slow_pitch_relax: float = 2.0,
    ):
        super().__init__(config, params)
        if not (isinstance(riccati_every, int) and riccati_every >= 1):
            raise ValueError(f"riccati_every = {riccati_every!r} must be a positive integer")
        self.allowed = ALLOWED if allowed is None else allowed
        self.riccati_every = riccati_every
        self.slow_pitch_relax = float(slow_pitch_relax)
        self.integrator_limit = integrator_limit
        self.lagged = not config.ideal_actuators
        self.tau_eff = effective_lags(self.table, self.allowed)
        self._R_cache: dict[Any, tuple[np.ndarray, np.ndarray]] = {}

    def _weights(self, trim, healthy) -> tuple[np.ndarray, np.ndarray]:
        """R of the virtual axes and each axis' time constant, for the healthy effectors."""
        key = (tuple(np.round(trim.x[[0, 2, 11]], 3)), tuple(healthy))
        if key not in self._R_cache:
            B = linearize(self.params, trim).B[np.ix_(list(virtual_rows(healthy)), healthy)]
            contrib = np.abs(B) * self.allowed["effector"][healthy]
            reach = contrib.max(axis=1)
            tau = self.tau_eff[healthy][contrib.argmax(axis=1)]
            self._R_cache[key] = (np.diag(1.0 / reach**2), tau)
        return self._R_cache[key]

    def on_start(self, ctx: EpisodeContext, d: Decoded) -> None:
        self._target(ctx, ctx.trim, np.arange(6))
        ctx.extra["z"] = np.zeros(3)

    def _target(self, ctx: EpisodeContext, trim, healthy) -> None:
        """A new design about ``trim`` for the ``healthy`` effectors: everything of it that does
        not move with the state is built here once, not at every step."""
        x_e = trim.x.copy()
        x_e[8] = 0.0
        healthy = np.asarray(healthy)
        R, tau = self._weights(ctx.trim, healthy)
        # as lqr: without the elevator, a pitch loop the 1 deg/s stabilizer can follow
        allowed = self.allowed if 2 in healthy else relaxed_pitch(self.allowed, self.slow_pitch_relax)
        vrows = virtual_rows(healthy)
        Aa, Ba, Q = self._augmented(x_e, vrows, tau, allowed)
        u_e = trim.u.copy()
        ctx.extra.update(
            x_e=x_e,
            u_e=u_e,
            k=trim.thrust_available,
            healthy=healthy,
            vrows=vrows,
            vrow_idx=np.array([_RIGID.index(r) for r in vrows]),
            P=None,  # a new design: no warm start (its size may differ, too)
            R=R,
            tau=tau,
            K=None,
            step=0,
            allowed=allowed,
            Aa=Aa,
            Ba=Ba,
            Q=Q,
            weights=1.0 / self.allowed["effector"][healthy] ** 2,
            lo_t=self.table[healthy, 0] - u_e[healthy],
            hi_t=self.table[healthy, 1] - u_e[healthy],
            rate_room=self.table[healthy, 2] * 2.0 * self.dt,  # Bodson: rate limits as per-sample bounds
            z_lim=self.integrator_limit * allowed["integral"],
        )

    def on_detection(self, ctx: EpisodeContext, d: Decoded, diag: dict) -> None:
        failures = self.identified_failures(ctx, d)
        healthy = np.flatnonzero(~ctx.detected)
        if healthy.size == 0:
            raise PolicyError("sdre: every effector is reported failed; nothing is left to allocate to")
        try:
            post = trim_for_failures(self.params, ctx.condition, failures, ctx.trim.u, initial=ctx.trim.values)
            diag["sdre"] = "regulating about the post-failure trim"
        except TrimError as exc:
            post = dataclasses.replace(ctx.trim)
            diag["sdre"] = f"no post-failure trim ({exc}); regulating about the pre-failure trim"
        self._target(ctx, post, healthy)

    def _integrators(self) -> np.ndarray:
        out = np.zeros((len(self._ctx), 3))
        for i, ctx in enumerate(self._ctx):
            if ctx is not None and "z" in ctx.extra:
                out[i] = ctx.extra["z"] / (self.integrator_limit * ctx.extra["allowed"]["integral"])
        return out

    def _augmented(self, x_e: np.ndarray, vrows, tau: np.ndarray, allowed: dict) -> tuple[np.ndarray, ...]:
        """The state-independent part of [rigid; virtual-axis lags (if lagged); integrators],
        its input matrix and Q; ``command`` writes A(x) into the rigid block (and the
        allocated effectors' side-effect roll, when roll is no virtual axis)."""
        n = len(_RIGID)
        nu = len(vrows)
        nv = nu if self.lagged else 0
        N = n + nv + 3
        Aa = np.zeros((N, N))
        Ba = np.zeros((N, nu))
        for k, row in enumerate(_RIGID.index(r) for r in vrows):
            if self.lagged:
                Aa[row, n + k] = 1.0
                Aa[n + k, n + k] = -1.0 / tau[k]
                Ba[n + k, k] = 1.0 / tau[k]
            else:
                Ba[row, k] = 1.0
        Aa[n + nv :, :n] = integrator_rows(x_e)
        q = [1 / allowed["state"] ** 2, np.full(nv, 1e-6), 1 / allowed["integral"] ** 2]
        return Aa, Ba, np.diag(np.concatenate(q))

    def command(self, ctx: EpisodeContext, d: Decoded) -> np.ndarray:
        e = ctx.extra
        x = d.x.copy()
        x[8] = d.psi_err
        x[11] = e["x_e"][11] + d.h_err
        A_x, B_x = sdc_matrix(self.params, e["x_e"], x, e["u_e"], _RIGID_IDX, e["k"])
        healthy = e["healthy"]
        Beff = B_x[e["vrow_idx"]][:, healthy]
        weights = e["weights"]
        if e["K"] is None or e["step"] % self.riccati_every == 0:
            n = len(_RIGID)
            Aa, Ba = e["Aa"].copy(), e["Ba"]
            Aa[:n, :n] = A_x
            if _ROLL_ROW not in e["vrows"]:
                # the roll the allocated effectors make as a side effect, per unit demand of each
                # virtual axis: B_roll times the allocation's pseudo-inverse
                winv = 1.0 / weights
                G = (winv[:, None] * Beff.T) @ np.linalg.pinv((Beff * winv) @ Beff.T, rcond=1e-10)
                side_roll = B_x[_RIGID.index(_ROLL_ROW), healthy] @ G
                if self.lagged:
                    Aa[_RIGID.index(_ROLL_ROW), n : n + len(e["vrows"])] = side_roll
                else:
                    Ba = Ba.copy()
                    Ba[_RIGID.index(_ROLL_ROW), :] = side_roll
            P = riccati(Aa, Ba, e["Q"], e["R"], e["P"])
            if P is None:  # the SDC pair lost stabilisability far from trim
                if e["K"] is None:
                    raise PolicyError("sdre: no stabilising Riccati solution at the start")
            else:  # hold the last gain otherwise
                e["P"], e["K"] = P, np.linalg.solve(e["R"], Ba.T @ P)
        e["step"] += 1
        dx = x[_RIGID_IDX] - e["x_e"][_RIGID_IDX]
        pos = d.positions[healthy]
        u_e = e["u_e"][healthy]
        if self.lagged:  # the accelerations the effectors deliver now
            v = -e["K"] @ np.concatenate((dx, Beff @ (pos - u_e), e["z"]))
        else:
            v = -e["K"] @ np.concatenate((dx, e["z"]))
        lo = np.minimum(np.maximum(e["lo_t"], pos - e["rate_room"] - u_e), 0.0)
        hi = np.maximum(np.minimum(e["hi_t"], pos + e["rate_room"] - u_e), 0.0)
        du, _sat = redistributed_pseudo_inverse(Beff, v, lo, hi, weights=weights)
        cmd = e["u_e"].copy()
        cmd[healthy] += du
        lim = e["z_lim"]
        e["z"] = np.clip(e["z"] + np.array([d.h_err, d.V_err, d.psi_err]) * self.dt, -lim, lim)
        return cmd
