"""``mpc``: linear model predictive control at the current trim, with the effectors' travel
and rate limits as constraints (Maciejowski and Jones, "MPC fault-tolerant flight control
case study: flight 1862", IFAC SAFEPROCESS 2003; the GARTEUR FM-AG16 entries).

The design model is ``lqr``'s (the rigid-body states, the healthy effectors' first-order
lags, the altitude, airspeed and heading error integrators, Bryson's weights, a zero-order
hold at the decision step; ``lqr_soft_stab``'s restrained stabilizer after an elevator jam),
and what MPC adds is the constraints:

- the travel limits bound the commands, and the rate limits (surfaces 40 deg/s, stabilizer
  1 deg/s, throttles 0.5 /s) bound the predicted change of each position per step;
- it reconfigures as ``lqr`` does at detection (the same switch: a new trim for the
  identified failure, the failed effector removed), and a jammed surface stays in the model
  as part of the post-failure trim, fixed at its observed position.

The model keeps ``lqr``'s "effective" lags (``lqr.effective_lags``: the stabilizer's is the
time its rate needs for its allowed motion, 1 s, not its 0.1 s servo lag). The terminal cost
must describe what the effectors can do beyond the horizon; with the servo lags it promised
pitch authority the 1 deg/s stabilizer cannot give, and flew the validation suites worse
(``python scripts/tune_mpc.py`` prints the grid the design was chosen from).

At each decision step it solves, over ``horizon`` steps (default 10, 0.5 s),

    min_V  sum_k (xi_k' Q xi_k + v_k' R v_k) + xi_N' S xi_N
    s.t.   xi_k+1 = Ad xi_k + Bd v_k,  lo - u0 <= v_k <= hi - u0,  abs(p_k+1 - p_k) <= rate dt,

with S the Riccati solution of the same model (``lqr``'s infinite-horizon cost-to-go), so
that without active constraints the first move is the LQR's. The QP is condensed (the
inputs alone are the variables: ``horizon`` x healthy effectors, at most 60) and dense; its
Hessian and constraint matrix change only at a redesign. The solver is DAQP (Arnström,
Bemporad and Axehill, IEEE TAC 2022), a dual active-set method for small dense QPs, warm-
started from the last solution shifted by one step; OSQP is offered too (``solver="osqp"``,
warm-started likewise), and ``benchmarks/bench_baselines.py`` measures both. If a solve fails,
the step falls back to the LQR law of the same design and says so in ``diagnostics``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .lqr import _RIGID, LQRDesign, LQRPolicy

__all__ = ["MPCPolicy", "QPData", "condense"]

SOLVERS = ("daqp", "osqp")


@dataclasses.dataclass
class QPData:
    """The condensed QP of one design: 1/2 V' H V + (F xi0)' V, with V within ``v_lo..v_hi``
    (travel) and ``rate_lo(xi0) <= A V <= rate_hi(xi0)`` (per-step rate limits)."""

    H: np.ndarray  # (N m, N m)
    F: np.ndarray  # (N m, n_xi)
    A: np.ndarray  # (N m, N m) rate rows
    M: np.ndarray  # (N m, n_xi): the rate rows' dependence on xi0
    r: np.ndarray  # (N m,) rate bound per row
    v_lo: np.ndarray  # (N m,)
    v_hi: np.ndarray
    m: int
    horizon: int
    solver: Any = None  # OSQP's workspace, set up once per design


def condense(des: LQRDesign, horizon: int, lo: np.ndarray, hi: np.ndarray, step: np.ndarray) -> QPData:
    """The condensed QP of ``des`` over ``horizon`` steps: ``lo``, ``hi`` travel and ``step``
    (rate x dt) of all six effectors; the design's healthy ones are the inputs."""
    Ad, Bd, Q, R, S = des.Ad, des.Bd, des.Q, des.R, des.S
    nx, m = Bd.shape
    N = horizon
    h = des.healthy
    Phi = np.zeros((N * nx, nx))
    Gam = np.zeros((N * nx, N * m))
    Ak = np.eye(nx)
    for k in range(N):
        Ak = Ad @ Ak
        Phi[k * nx : (k + 1) * nx] = Ak
        for j in range(k + 1):
            Gam[k * nx : (k + 1) * nx, j * m : (j + 1) * m] = np.linalg.matrix_power(Ad, k - j) @ Bd
    Qbar = np.zeros((N * nx, N * nx))
    for k in range(N):
        Qbar[k * nx : (k + 1) * nx, k * nx : (k + 1) * nx] = S if k == N - 1 else Q
    H = 2.0 * (Gam.T @ Qbar @ Gam + np.kron(np.eye(N), R))
    H = 0.5 * (H + H.T)
    F = 2.0 * Gam.T @ Qbar @ Phi
    # rate rows: the change of each healthy effector's position over each step
    n_r = len(_RIGID)
    if des.lagged:  # positions are states n_r .. n_r + m of xi
        sel = np.zeros((m, nx))
        sel[np.arange(m), n_r + np.arange(m)] = 1.0
        full_phi = np.vstack([np.eye(nx), Phi])  # xi_0 .. xi_N
        full_gam = np.vstack([np.zeros((nx, N * m)), Gam])
        A = np.zeros((N * m, N * m))
        M = np.zeros((N * m, nx))
        for k in range(N):
            rows = slice(k * m, (k + 1) * m)
            nxt, cur = slice((k + 1) * nx, (k + 2) * nx), slice(k * nx, (k + 1) * nx)
            A[rows] = sel @ (full_gam[nxt] - full_gam[cur])
            M[rows] = sel @ (full_phi[nxt] - full_phi[cur])
    else:  # ideal actuators: the position is the command, so v_k - v_k-1 (v_-1: where it is)
        A = np.eye(N * m) - np.eye(N * m, k=-m)
        M = np.zeros((N * m, nx))  # the current position enters through the offset (see MPCPolicy)
    return QPData(
        H=H,
        F=F,
        A=A,
        M=M,
        r=np.tile(step[h], N),
        v_lo=np.tile(lo[h] - des.u0[h], N),
        v_hi=np.tile(hi[h] - des.u0[h], N),
        m=m,
        horizon=N,
    )


class MPCPolicy(LQRPolicy):
    """``mpc``: see the module docstring. ``horizon`` in decision steps; ``solver`` one of
    ``SOLVERS``; the other keywords are ``LQRPolicy``'s (its weights and switch)."""

    name = "mpc"
    HORIZON = 10  # decision steps: 0.5 s at 20 Hz (the terminal cost carries the rest; see tune_mpc.py's grid)
    STABILIZER_RESTRAINT = 30.0  # lqr_soft_stab's (``SoftStabilizerLQRPolicy``)

    def __init__(self, config, params, horizon: int | None = None, solver: str = "daqp", **kwargs: Any):
        super().__init__(config, params, **kwargs)
        horizon = self.HORIZON if horizon is None else horizon
        if isinstance(horizon, bool) or not isinstance(horizon, int) or not 1 <= horizon <= 100:
            raise ValueError(f"horizon = {horizon!r}: allowed is an integer number of steps in [1, 100]")
        if solver not in SOLVERS:
            raise ValueError(f"solver = {solver!r}: allowed {', '.join(SOLVERS)}")
        self.horizon = horizon
        self.solver = solver
        self._step = self.table[:, 2] * self.dt
        self._qps: dict[int, tuple[LQRDesign, QPData]] = {}

    def _resize(self, n: int) -> None:
        super()._resize(n)
        self._warm: list[np.ndarray | None] = [None] * n  # each env's last QP solution

    def _use(self, ctx, des: LQRDesign) -> None:
        super()._use(ctx, des)
        self._warm[ctx.index] = None  # a new design: the last solution belongs to another QP

    def _qp(self, des: LQRDesign) -> QPData:
        entry = self._qps.get(id(des))
        if entry is None or entry[0] is not des:
            if len(self._qps) > 256:
                self._qps.clear()
            entry = (des, condense(des, self.horizon, self.table[:, 0], self.table[:, 1], self._step))
            self._qps[id(des)] = entry
        return entry[1]

    def command_batch(self, D) -> np.ndarray:
        dx = D.x[:, list(_RIGID)] - self._x0
        dx[:, 8] = D.psi_err
        dx[:, 9] = D.h_err
        cmd = self._u0.copy()
        for i, ctx in enumerate(self._ctx):
            des = ctx.extra["design"]  # the one LQRPolicy._use switched to
            h = des.healthy
            pos_dev = D.positions[i, h] - des.u0[h]
            xi0 = np.concatenate([dx[i], pos_dev, self._z[i]] if des.lagged else [dx[i], self._z[i]])
            v0 = self._solve(i, des, xi0, pos_dev)
            cmd[i, h] = des.u0[h] + v0
        err = np.stack([D.h_err, D.V_err, D.psi_err], axis=1)
        self._z = np.clip(self._z + err * self.dt, -self._lim, self._lim)
        return cmd

    def _solve(self, i: int, des: LQRDesign, xi0: np.ndarray, pos_dev: np.ndarray) -> np.ndarray:
        qp = self._qp(des)
        f = qp.F @ xi0
        off = qp.M @ xi0
        if not des.lagged:  # the first step's change starts from where the effectors are
            off = off.copy()
            off[: qp.m] -= pos_dev
        # always feasible: holding every effector where it is meets each rate row and the travel
        lo_r, hi_r = -qp.r - off, qp.r - off
        warm = self._warm[i]  # shifted one step on, its last move repeated: the warm start
        start = None if warm is None else np.concatenate([warm[qp.m :], warm[-qp.m :]])
        if self.solver == "daqp":
            import daqp

            x, _, flag, _ = daqp.solve(
                qp.H,
                f,
                qp.A,
                np.concatenate([qp.v_hi, hi_r]),
                np.concatenate([qp.v_lo, lo_r]),
                np.zeros(2 * qp.H.shape[0], dtype=np.intc),
                primal_start=start,
            )
            ok = flag >= 1
        else:
            x, ok = self._solve_osqp(qp, f, lo_r, hi_r, start)
        if not ok or x is None or not np.all(np.isfinite(x)):
            self.diagnostics[i]["mpc"] = "QP not solved at a step; flew the LQR law of the design there"
            v = -des.K @ xi0
            return np.clip(v, qp.v_lo[: qp.m], qp.v_hi[: qp.m])
        self._warm[i] = np.asarray(x, float)
        return self._warm[i][: qp.m]

    @staticmethod
    def _solve_osqp(qp: QPData, f, lo_r, hi_r, start):
        import osqp
        import scipy.sparse as sp

        lo = np.concatenate([qp.v_lo, lo_r])
        hi = np.concatenate([qp.v_hi, hi_r])
        if qp.solver is None:
            qp.solver = osqp.OSQP()
            A = sp.csc_matrix(np.vstack([np.eye(qp.H.shape[0]), qp.A]))
            qp.solver.setup(
                sp.csc_matrix(np.triu(qp.H)), f, A, lo, hi, verbose=False, eps_abs=1e-6, eps_rel=1e-6, polishing=False
            )
        else:
            qp.solver.update(q=f, l=lo, u=hi)
        if start is not None:
            qp.solver.warm_start(x=start)
        res = qp.solver.solve(raise_error=False)
        return res.x, res.info.status_val in (1, 2)
