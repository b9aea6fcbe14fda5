"""Counter-based random numbers inside the compiled kernels: Philox4x64-10.

Philox (Salmon, Moraes, Dror and Shaw 2011, "Parallel random numbers: as easy as 1, 2, 3",
SC'11) maps a 256-bit counter and a 128-bit key to 256 random bits through 10 rounds of
multiply-and-xor. Nothing is carried from one draw to the next, so each aircraft's
turbulence and sensor noise are a pure function of its episode key and its step count:
the batched kernel draws them in place, on any thread, in any order, and a batch stays
bit for bit equal to the same aircraft flown one by one.

This is the generator behind numpy's ``numpy.random.Philox``, and a test checks that the
two give the same bits; normals come from pairs of 32-bit uniforms by the polar method.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import njit_noalloc

__all__ = ["philox4x64", "standard_normals"]

_M0 = np.uint64(0xD2E7470EE14C6C93)
_M1 = np.uint64(0xCA5A826395121157)
_W0 = np.uint64(0x9E3779B97F4A7C15)
_W1 = np.uint64(0xBB67AE8584CAA73B)
_LO32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_S11 = np.uint64(11)
_TWO_M31 = 2.0**-31


@njit(cache=True, inline="always")
def _mulhilo(a, b):
    """The high and low 64 bits of the 128-bit product a * b."""
    a_lo, a_hi = a & _LO32, a >> _S32
    b_lo, b_hi = b & _LO32, b >> _S32
    p0 = a_lo * b_lo
    p1 = a_lo * b_hi
    p2 = a_hi * b_lo
    mid = (p0 >> _S32) + (p1 & _LO32) + (p2 & _LO32)
    hi = a_hi * b_hi + (p1 >> _S32) + (p2 >> _S32) + (mid >> _S32)
    return hi, a * b


@njit(cache=True)
def philox4x64(c0, c1, c2, c3, k0, k1):
    """Philox4x64-10 of the counter (c0, c1, c2, c3) under the key (k0, k1), all uint64."""
    for r in range(10):
        if r > 0:
            k0 += _W0
            k1 += _W1
        hi0, lo0 = _mulhilo(_M0, c0)
        hi1, lo1 = _mulhilo(_M1, c2)
        c0, c1, c2, c3 = hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0
    return c0, c1, c2, c3


@njit(cache=True, inline="always")
def _signed(w):
    """Two uniforms in [-1, 1) from the halves of a 64-bit word."""
    return (w >> _S32) * _TWO_M31 - 1.0, (w & _LO32) * _TWO_M31 - 1.0


@njit_noalloc
def standard_normals(key, step, out, n):
    """``out[:n]`` = n standard normal draws from the counters (``step``, 0, 0, 0),
    (``step``, 1, 0, 0), ... under ``key`` (two uint64), by Marsaglia's polar method (Marsaglia
    and Bray 1964, "A convenient method for generating normal variables", SIAM Review 6(3)):
    a pair of 32-bit uniforms (u, v) in the unit disc, s = u^2 + v^2, gives the two normals
    u sqrt(-2 ln s / s) and v sqrt(-2 ln s / s). It needs no sine or cosine, which made
    Box-Muller cost three times the generator itself; pairs outside the disc (1 - pi/4 of
    them) are skipped, so a draw uses as many counters as it needs, always the same ones."""
    k0, k1 = key[0], key[1]
    s = np.uint64(step)
    zero = np.uint64(0)
    i = 0
    block = np.uint64(0)
    one = np.uint64(1)
    while i < n:
        w0, w1, w2, w3 = philox4x64(s, block, zero, zero, k0, k1)
        block += one
        for j in range(4):
            w = w0 if j == 0 else w1 if j == 1 else w2 if j == 2 else w3
            u, v = _signed(w)
            r2 = u * u + v * v
            if r2 >= 1.0 or r2 == 0.0 or i >= n:
                continue
            f = math.sqrt(-2.0 * math.log(r2) / r2)
            out[i] = u * f
            if i + 1 < n:
                out[i + 1] = v * f
            i += 2
