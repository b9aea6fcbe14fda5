"""Dryden turbulence (MIL-F-8785C), translational gusts in body axes, for a batch.

Shaping filters (MIL-F-8785C, continuous form), with airspeed V and scale length L:

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2

and H_w like H_v. They are driven by unit white noise and discretised exactly (zero-order
hold on the noise, matrix exponential) at the control step. Medium and high altitude
(above 2000 ft): L_u = L_v = L_w = 1750 ft = 533.4 m, isotropic sigma. The intensities
below approximate the MIL-F-8785C exceedance chart at 10^-2 (light), 10^-3 (moderate)
and 10^-5 (severe) probability near 4000 m; rotational gusts are not modelled.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.linalg import expm, solve_discrete_lyapunov

__all__ = ["INTENSITY_SIGMA_M_S", "SCALE_LENGTH_M", "DrydenTurbulence"]

INTENSITY_SIGMA_M_S = {"light": 1.5, "moderate": 3.0, "severe": 6.0}
SCALE_LENGTH_M = 533.4


def _discrete(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of x' = A x + B w for white noise w of unit spectral density:
    x_{k+1} = Ad x_k + chol(Qd) n_k, n_k ~ N(0, I)."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = B @ B.T
    M[n:, n:] = A.T
    E = expm(M * dt)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    Qd = 0.5 * (Qd + Qd.T)
    return Ad, np.linalg.cholesky(Qd + 1e-18 * np.eye(n))


class DrydenTurbulence:
    """Gust velocities (u, v, w body axes, m/s) for N aircraft at a fixed step ``dt``.

    The filters are designed for the reference airspeed ``V`` (m/s); the state of each
    aircraft's filters is kept here and advanced with noise drawn from that aircraft's
    generator, so a batch reproduces N single aircraft exactly.
    """

    def __init__(self, intensity: str, n: int, dt: float, V: float, scale_length_m: float = SCALE_LENGTH_M):
        if intensity not in INTENSITY_SIGMA_M_S:
            raise ValueError(f"turbulence {intensity!r} is unknown; allowed: {[None, *INTENSITY_SIGMA_M_S]}")
        self.sigma = INTENSITY_SIGMA_M_S[intensity]
        L, s = scale_length_m, self.sigma
        tau = L / V
        # u: x' = -x/tau + w, gust = s sqrt(2 L/(pi V)) / tau * x
        Au = np.array([[-1.0 / tau]])
        Bu = np.array([[1.0]])
        self._Adu, self._Gu = _discrete(Au, Bu, dt)
        # MIL-F-8785C's filters assume unit one-sided white noise; ours has unit two-sided
        # spectral density, hence the factor sqrt(pi) that makes the gust std equal sigma
        self._Cu = math.sqrt(math.pi) * s * math.sqrt(2 * L / (math.pi * V)) / tau
        # v, w: controllable canonical form of (1 + sqrt3 tau s) / (1 + tau s)^2
        Av = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
        Bv = np.array([[0.0], [1.0]])
        self._Adv, self._Gv = _discrete(Av, Bv, dt)
        k = math.sqrt(math.pi) * s * math.sqrt(L / (math.pi * V)) / tau**2
        self._Cv = np.array([k, k * math.sqrt(3.0) * tau])
        # stationary covariances, so a reset starts the filters in steady state
        self._Su = np.linalg.cholesky(solve_discrete_lyapunov(self._Adu, self._Gu @ self._Gu.T))
        self._Sv = np.linalg.cholesky(solve_discrete_lyapunov(self._Adv, self._Gv @ self._Gv.T))
        self.state = np.zeros((n, 5))

    def reset(self, i: int, rng: np.random.Generator) -> None:
        """Start aircraft i's filters in their stationary distribution."""
        n = rng.standard_normal(5)
        s = self.state[i]
        s[0:1] = self._Su @ n[0:1]
        s[1:3] = self._Sv @ n[1:3]
        s[3:5] = self._Sv @ n[3:5]

    def step_one(self, i: int, rng: np.random.Generator) -> np.ndarray:
        """Advance aircraft i's filters one step; its gust (u, v, w) in m/s."""
        n = rng.standard_normal(5)
        _filter_step(self.state[i], n, self._Adu, self._Gu, self._Adv, self._Gv)
        return self.gust(i)

    def gust(self, i: int) -> np.ndarray:
        out = np.empty(3)
        _filter_out(self.state[i], self._Cu, self._Cv, out)
        return out


# Explicit scalar loops, not numpy matmul: matmul's SIMD path depends on memory
# alignment, so it can round differently for a pickled copy of the same arrays.
@njit(cache=True)
def _filter_step(s, n, Adu, Gu, Adv, Gv):
    s[0] = Adu[0, 0] * s[0] + Gu[0, 0] * n[0]
    for j in (1, 3):
        a = Adv[0, 0] * s[j] + Adv[0, 1] * s[j + 1] + Gv[0, 0] * n[j] + Gv[0, 1] * n[j + 1]
        b = Adv[1, 0] * s[j] + Adv[1, 1] * s[j + 1] + Gv[1, 0] * n[j] + Gv[1, 1] * n[j + 1]
        s[j] = a
        s[j + 1] = b


@njit(cache=True)
def _filter_out(s, Cu, Cv, out):
    out[0] = Cu * s[0]
    out[1] = Cv[0] * s[1] + Cv[1] * s[2]
    out[2] = Cv[0] * s[3] + Cv[1] * s[4]
