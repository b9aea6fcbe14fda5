"""Invariants and closed-form checks of the 6DOF model."""

import math

import numpy as np
import pytest

from fault_aircraft_env.dynamics import derivatives
from fault_aircraft_env.simulate import simulate
from fault_aircraft_env.state import Y


def test_trim_is_equilibrium(params, normal_trim):
    xdot = derivatives(normal_trim.x, normal_trim.u, params)
    assert np.max(np.abs(xdot[:9])) < 1e-8
    # level flight: no climb, flies north at the trim airspeed
    assert abs(xdot[11]) < 1e-8
    assert xdot[9] == pytest.approx(162.2893, abs=1e-3)


def test_outputs(params, normal_trim):
    _, y = derivatives(normal_trim.x, normal_trim.u, params, with_outputs=True)
    assert y[Y.V] == pytest.approx(162.2893, abs=1e-3)
    assert y[Y.mach] == pytest.approx(0.5, abs=1e-9)
    assert y[Y.qbar] == pytest.approx(10787.0, abs=0.1)
    # level flight with q = 0: w_dot = 0 gives nz = cos(theta) exactly
    assert y[Y.nz] == pytest.approx(math.cos(normal_trim.x[7]), abs=1e-9)
    assert y[Y.gamma] == pytest.approx(0.0, abs=1e-9)


def test_engine_out_yaws_toward_failed_engine(params, normal_trim):
    # left engine (1) dead and windmilling: nose left (r_dot < 0) and slows down
    xdot = derivatives(normal_trim.x, normal_trim.u, params, thrust_available=(0.0, 1.0))
    assert xdot[5] < 0
    assert xdot[0] < 0
    xdot2 = derivatives(normal_trim.x, normal_trim.u, params, thrust_available=(1.0, 0.0))
    assert xdot2[5] == pytest.approx(-xdot[5], rel=1e-12)


def test_windmilling_drag_magnitude(params, normal_trim):
    # D_wm = C_wm A_inlet qbar; no thrust either way: compare k=0 against dT=0 with k=1.
    # Without the alpha-dot terms, so that the drag's u_dot cannot reach q_dot through alpha_dot.
    params = params.replace(CLad=0.0, Cmad=0.0)
    u = normal_trim.u.copy()
    u[0] = 0.0
    a = derivatives(normal_trim.x, u, params, thrust_available=(1.0, 1.0))
    b = derivatives(normal_trim.x, u, params, thrust_available=(0.0, 1.0))
    D = params.C_wm * params.A_inlet * 10787.0
    assert (a[0] - b[0]) * params.m == pytest.approx(D, rel=1e-4)
    # yaw moment of the drag about z: -(-yT)(-D) = -yT D
    assert (b[5] - a[5]) * params.Izz == pytest.approx(-params.yT * D, rel=1e-4)
    # windmilling drag acts at z = 0: no pitching moment
    assert b[4] == pytest.approx(a[4], abs=1e-12)


def _mirror_x(x):
    m = x.copy()
    m[[1, 3, 5, 6, 8, 10]] *= -1  # v, p, r, phi, psi, y_E
    return m


def _mirror_u(u):
    m = u.copy()
    m[[0, 1]] = u[[1, 0]]
    m[[3, 4]] *= -1  # da, dr
    return m


def test_left_right_mirror_symmetry(params, normal_trim):
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = normal_trim.x + rng.normal(0, [3, 3, 3, 0.1, 0.1, 0.1, 0.2, 0.1, 0.5, 100, 100, 50])
        u = normal_trim.u + rng.normal(0, [0.1, 0.1, 0.05, 0.05, 0.05, 0.01])
        k = rng.uniform(0, 1, 2)
        a = derivatives(x, u, params, thrust_available=k)
        b = derivatives(_mirror_x(x), _mirror_u(u), params, thrust_available=k[::-1])
        np.testing.assert_allclose(_mirror_x(a), b, rtol=1e-10, atol=1e-10)


def test_heading_and_position_invariance(params, normal_trim):
    x = normal_trim.x.copy()
    base = derivatives(x, normal_trim.u, params)
    x2 = x.copy()
    x2[8] = 1.234
    x2[9:11] = (5e4, -3e3)
    d = derivatives(x2, normal_trim.u, params)
    np.testing.assert_allclose(d[:9], base[:9], atol=1e-12)
    # the ground track turns with the heading
    assert d[9] == pytest.approx(base[9] * math.cos(1.234), rel=1e-9)
    assert d[10] == pytest.approx(base[9] * math.sin(1.234), rel=1e-9)


def test_wind_only_changes_air_data(params, normal_trim):
    # a 20 m/s tailwind while flying 20 m/s faster over ground: same air data, same forces
    x = normal_trim.x.copy()
    x[0] += 20.0 * math.cos(x[7])
    x[2] += 20.0 * math.sin(x[7])
    wind = np.array([20.0, 0.0, 0.0])  # from behind, heading north
    _, y0 = derivatives(normal_trim.x, normal_trim.u, params, with_outputs=True)
    d, y = derivatives(x, normal_trim.u, params, wind_ned=wind, with_outputs=True)
    assert y[Y.V] == pytest.approx(y0[Y.V], rel=1e-9)
    assert y[Y.alpha] == pytest.approx(y0[Y.alpha], abs=1e-9)
    assert d[9] == pytest.approx(162.2893 + 20.0, abs=1e-3)


def test_ixz_is_in_the_equations(params, normal_trim):
    p2 = params.replace(Ixz=2e5)
    x = normal_trim.x.copy()
    x[3] = 0.1  # roll rate couples into yaw through Ixz
    a = derivatives(x, normal_trim.u, params)
    b = derivatives(x, normal_trim.u, p2)
    assert abs(a[5] - b[5]) > 1e-4


def test_alpha_dot_fixed_point_is_converged(params, normal_trim):
    # at an off-trim state, alpha_dot from the output matches the finite difference of alpha
    x = normal_trim.x.copy()
    x[2] += 5.0
    res = simulate(params, x, normal_trim.u, 0.02, dt=0.001)
    al = res.y[:, Y.alpha]
    fd = (al[2] - al[0]) / 0.002
    assert res.y[1, Y.alpha_dot] == pytest.approx(fd, rel=1e-3)
