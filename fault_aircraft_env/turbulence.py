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
from scipy.linalg import expm, solve_discrete_lyapunov

from .jit import njit_noalloc

__all__ = ["INTENSITY_SIGMA_M_S", "N_GUST_PARAMS", "N_GUST_STATE", "SCALE_LENGTH_M", "DrydenTurbulence", "gust_step"]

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


N_GUST_STATE = 5  # filter states per aircraft: u (1), v (2), w (2)
N_GUST_PARAMS = 13  # ``DrydenTurbulence.packed``: Adu, Gu, Adv (4), Gv (4), Cu, Cv (2)


class DrydenTurbulence:
    """The Dryden filters of one intensity, for aircraft at a fixed step ``dt``.

    The filters are designed for the reference airspeed ``V`` (m/s). Each aircraft's filter
    state (``N_GUST_STATE`` numbers) lives with the aircraft: :meth:`stationary` draws a
    start, and the compiled kernel advances it with :func:`gust_step`, driven by that
    aircraft's counter-based normals (``fault_aircraft_env.rng``), so a batch reproduces N
    single aircraft exactly.
    """

    def __init__(self, intensity: str, dt: float, V: float, scale_length_m: float = SCALE_LENGTH_M):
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

    def stationary(self, rng: np.random.Generator) -> np.ndarray:
        """A filter state drawn from the filters' stationary distribution."""
        n = rng.standard_normal(N_GUST_STATE)
        s = np.empty(N_GUST_STATE)
        s[0:1] = self._Su @ n[0:1]
        s[1:3] = self._Sv @ n[1:3]
        s[3:5] = self._Sv @ n[3:5]
        return s

    def packed(self) -> np.ndarray:
        """The discrete filters as the ``N_GUST_PARAMS`` vector :func:`gust_step` reads."""
        return np.concatenate(
            [self._Adu.ravel(), self._Gu.ravel(), self._Adv.ravel(), self._Gv.ravel(), [self._Cu], self._Cv]
        )


# Explicit scalar loops, not numpy matmul: matmul's SIMD path depends on memory
# alignment, so it can round differently for a pickled copy of the same arrays.
@njit_noalloc
def gust_step(s, noise, tp, out):
    """Advance one aircraft's filter state ``s`` one step with unit normals ``noise`` (5),
    under the packed filters ``tp``; its gust (u, v, w) in body axes, m/s, into ``out``."""
    s[0] = tp[0] * s[0] + tp[1] * noise[0]
    for j in (1, 3):
        a = tp[2] * s[j] + tp[3] * s[j + 1] + tp[6] * noise[j] + tp[7] * noise[j + 1]
        b = tp[4] * s[j] + tp[5] * s[j + 1] + tp[8] * noise[j] + tp[9] * noise[j + 1]
        s[j] = a
        s[j + 1] = b
    out[0] = tp[10] * s[0]
    out[1] = tp[11] * s[1] + tp[12] * s[2]
    out[2] = tp[11] * s[3] + tp[12] * s[4]
