"""Weighted pseudo-inverse control allocation with redistribution.

Solve ``B du = v`` for effector increments ``du`` within ``[lo, hi]``, minimising
``du' W du``: the weighted pseudo-inverse ``du = W^-1 B' (B W^-1 B')^+ v``. When an
effector saturates it is fixed at its limit, its contribution is taken out of ``v``,
and the rest is redistributed over the remaining effectors (the redistributed
pseudo-inverse: Durham 1993, "Constrained control allocation", J. Guidance 16(4);
Bodson 2002, "Evaluation of optimization methods for control allocation", J. Guidance
25(4), which also recommends treating rate limits as per-sample position limits).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["redistributed_pseudo_inverse"]


def redistributed_pseudo_inverse(
    B: np.ndarray, v: np.ndarray, lo: np.ndarray, hi: np.ndarray, weights: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Effector increments for the demand ``v`` (k axes) with ``B`` (k x m), within bounds.

    Returns ``(du, saturated)``. Exact (``B du = v``) when no effector saturates and B has
    full row rank; otherwise the demand is met as far as the free effectors allow.
    """
    B = np.asarray(B, float)
    v = np.asarray(v, float)
    m = B.shape[1]
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    if lo.shape != (m,) or hi.shape != (m,) or np.any(lo > hi):
        raise ValueError(f"bounds must be two arrays of {m} with lo <= hi")
    winv = np.ones(m) if weights is None else 1.0 / np.asarray(weights, float)
    du = np.zeros(m)
    free = np.ones(m, dtype=np.bool_)
    _redistribute(np.ascontiguousarray(B), np.ascontiguousarray(v), lo, hi, winv, du, free)
    return du, ~free


@njit(cache=True)
def _redistribute(B, v, lo, hi, winv, du, free):
    """The redistribution loop, compiled: SDRE allocates at every step of every aircraft."""
    m = B.shape[1]
    for _ in range(m):
        f = np.flatnonzero(free)
        if f.size == 0:
            break
        residual = v.copy()
        for j in range(m):
            if not free[j]:
                residual -= B[:, j] * du[j]
        Bf = np.ascontiguousarray(B[:, f])
        Wf = winv[f]
        G = (Bf * Wf) @ Bf.T
        step = Wf * (Bf.T @ (np.linalg.pinv(G, rcond=1e-10) @ residual))
        out = False
        for c in range(f.size):
            j = f[c]
            du[j] = step[c]
            if du[j] < lo[j] or du[j] > hi[j]:
                du[j] = min(max(du[j], lo[j]), hi[j])
                free[j] = False
                out = True
        if not out:
            break
