"""The in-kernel random numbers and the Dryden gusts they drive, against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fault_aircraft_env.rng import philox4x64, standard_normals
from fault_aircraft_env.turbulence import INTENSITY_SIGMA_M_S, SCALE_LENGTH_M, DrydenTurbulence, gust_step

KEY = np.array([0x0123456789ABCDEF, 0xFEDCBA9876543210], dtype=np.uint64)


@pytest.mark.parametrize("counter", [(0, 0), (41, 7), (2**64 - 2, 3)])
def test_philox_is_numpys_philox4x64_bit_for_bit(counter):
    c0, c1 = counter
    bits = np.random.Philox(counter=np.array([c0, c1, 0, 0], dtype=np.uint64), key=KEY)
    expected = bits.random_raw(4)  # numpy increments the counter before each block
    got = philox4x64(np.uint64(c0 + 1), np.uint64(c1), np.uint64(0), np.uint64(0), KEY[0], KEY[1])
    np.testing.assert_array_equal(np.array(got, dtype=np.uint64), expected)


def test_standard_normals_have_the_normal_moments_and_no_serial_correlation():
    n, steps = 27, 40_000  # as the kernel draws them: 27 per aircraft and step
    z = np.empty((steps, n))
    for s in range(steps):
        standard_normals(KEY, s, z[s], n)
    flat = z.ravel()  # 1.08M draws: the standard errors of the moments are about 1e-3
    assert abs(flat.mean()) < 5e-3
    assert abs(flat.std() - 1.0) < 5e-3
    assert abs(np.mean(flat**4) - 3.0) < 3e-2
    assert abs(np.mean(flat < -1.959964) - 0.025) < 1e-3  # the tail, not only the moments
    assert abs(np.corrcoef(z[:-1, 0], z[1:, 0])[0, 1]) < 0.02  # step to step
    assert abs(np.corrcoef(z[:, 0], z[:, 1])[0, 1]) < 0.02  # channel to channel
    again = np.empty(n)
    standard_normals(KEY, 123, again, n)
    np.testing.assert_array_equal(again, z[123])  # a pure function of key and counter


def test_dryden_gusts_have_their_intensity_and_correlation_time():
    dt, V = 0.05, 150.0
    turb = DrydenTurbulence("moderate", dt, V)
    tp = turb.packed()
    state = turb.stationary(np.random.default_rng(0))
    steps = 100_000
    gusts = np.empty((steps, 3))
    z = np.empty(5)
    for k in range(steps):
        standard_normals(KEY, k, z, 5)
        gust_step(state, z, tp, gusts[k])
    sigma = INTENSITY_SIGMA_M_S["moderate"]
    # 5000 s of flight against correlation times of 3.6 s: the std is known to a few %
    np.testing.assert_allclose(gusts.std(axis=0), sigma, rtol=0.08)
    # u is first-order: its autocorrelation at lag k is exp(-V k dt / L)
    u = gusts[:, 0] - gusts[:, 0].mean()
    lag = 20
    rho = float(np.mean(u[:-lag] * u[lag:]) / np.mean(u * u))
    assert rho == pytest.approx(math.exp(-V * lag * dt / SCALE_LENGTH_M), abs=0.05)
