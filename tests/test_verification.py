"""Verification and hardening: JSBSim cross-check, rigid-body check cases,
property-based tests and hostile input."""

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fault_aircraft_env.dynamics import derivatives
from fault_aircraft_env.env import FaultAircraftEnv
from fault_aircraft_env.linearize import linearize
from fault_aircraft_env.params import ParamsError, default_params, load_params
from fault_aircraft_env.simulate import simulate
from fault_aircraft_env.trim import FlightCondition, TrimError, trim_normal

FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# --- JSBSim ------------------------------------------------------------------------------
# Tolerances, about 2-3x the differences measured (docs/verification.md table): JSBSim integrates with
# Adams-Bashforth at 200 Hz against our RK4 at 100 Hz, takes alpha-dot as a difference of
# successive states, and the doublets' control steps land on different sample instants.
# Altitude drifts most (a few m after 40 s) because both aircraft slowly enter the spiral
# and phugoid, which amplify any small difference.
JSBSIM_TOL = {
    "alpha_deg": 0.15,
    "beta_deg": 0.2,
    "p_deg_s": 0.6,
    "q_deg_s": 0.4,
    "r_deg_s": 0.3,
    "phi_deg": 0.5,
    "theta_deg": 0.15,
    "psi_deg": 0.25,
    "V_m_s": 0.25,
    "h_m": 10.0,
}


@pytest.mark.slow
def test_jsbsim_flies_the_same_aircraft(tmp_path):
    from fault_aircraft_env.jsbsim_check import main  # jsbsim is a test dependency: missing, this fails

    out = tmp_path / "v.json"
    assert main(["--json", str(out), "--out", str(tmp_path)]) == 0
    res = json.loads(out.read_text())["maneuvers"]
    assert set(res) == {"elevator_doublet", "aileron_doublet", "rudder_doublet", "left_engine_loss", "rudder_step_2deg"}
    for name, r in res.items():
        assert r["duration_s"] >= 30.0
        for key, tol in JSBSIM_TOL.items():
            assert r["max_abs_diff"][key] < tol, (name, key, r["max_abs_diff"][key])
    assert (tmp_path / "jsbsim_rudder_doublet.png").is_file()


# --- rigid-body check cases (NASA TM-2015-218675, "tumbling brick") -------------------------
def _no_aero(p, Ixz=0.0):
    zero = {
        k: 0.0
        for k in (
            "CL0 CLa Cma CLad Cmad CLq Cmq CLde Cmde CLih Cmih CYb Clb Cnb CYp Clp Cnp CYr Clr Cnr "
            "CYda Clda Cnda CYdr Cldr Cndr CD0 K_polar Cm0 C_wm"
        ).split()
    }
    return p.replace(Ixz=Ixz, **zero)


@pytest.mark.parametrize("Ixz", [0.0, 3.0e5])
def test_torque_free_rotation_conserves_momentum_and_energy(params, Ixz):
    p = _no_aero(params, Ixz)
    x0 = np.zeros(12)
    x0[0:3] = (100.0, 5.0, -3.0)
    x0[3:6] = (0.05, 0.03, 0.6)  # spin about the major axis (stable), with a wobble
    x0[11] = 8000.0
    u0 = np.zeros(6)
    r = simulate(p, x0, u0, 60.0, dt=0.005, stop_on_ground=False)
    I = np.array([[p.Ixx, 0, -p.Ixz], [0, p.Iyy, 0], [-p.Ixz, 0, p.Izz]])

    def dcm(x):
        cf, sf, ct, stt, cp, sp = (
            math.cos(x[6]),
            math.sin(x[6]),
            math.cos(x[7]),
            math.sin(x[7]),
            math.cos(x[8]),
            math.sin(x[8]),
        )
        return np.array(
            [
                [ct * cp, sf * stt * cp - cf * sp, cf * stt * cp + sf * sp],
                [ct * sp, sf * stt * sp + cf * cp, cf * stt * sp - sf * cp],
                [-stt, sf * ct, cf * ct],
            ]
        )

    H = np.array([dcm(x) @ (I @ x[3:6]) for x in r.x])  # angular momentum, earth axes
    E = np.array([0.5 * x[3:6] @ I @ x[3:6] for x in r.x])
    assert np.max(np.abs(H - H[0])) / np.linalg.norm(H[0]) < 1e-9
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-9
    # translation is exact free fall: earth-axis velocity (v_N, v_E, v_D + g t)
    v = np.array([dcm(x) @ x[0:3] for x in r.x])
    v0 = dcm(r.x[0]) @ r.x[0, 0:3]
    np.testing.assert_allclose(v[:, 0:2], np.tile(v0[0:2], (len(v), 1)), atol=1e-8)
    np.testing.assert_allclose(v[:, 2], v0[2] + 9.80665 * r.t, atol=1e-8)
    np.testing.assert_allclose(r.x[:, 11], 8000.0 - v0[2] * r.t - 0.5 * 9.80665 * r.t**2, atol=1e-6)


# --- properties (hypothesis) ---------------------------------------------------------------
finite = st.floats(-1.0, 1.0, allow_nan=False)


@FAST
@given(
    st.lists(finite, min_size=12, max_size=12),
    st.lists(finite, min_size=6, max_size=6),
    st.floats(-math.pi, math.pi),
    st.floats(-1e5, 1e5),
    st.floats(-1e5, 1e5),
)
def test_heading_and_position_invariance(dx, du, psi, north, east):
    p = default_params()
    tr = trim_normal(p)
    x = tr.x + np.array(dx) * [5, 5, 5, 0.1, 0.1, 0.1, 0.3, 0.2, 0, 0, 0, 200]
    u = tr.u + np.array(du) * [0.2, 0.2, 0.1, 0.1, 0.1, 0.02]
    a = derivatives(x, u, p)
    x2 = x.copy()
    x2[8], x2[9], x2[10] = psi, north, east
    b = derivatives(x2, u, p)
    np.testing.assert_allclose(a[:9], b[:9], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a[11], b[11], rtol=1e-12, atol=1e-9)


@FAST
@given(
    st.lists(finite, min_size=12, max_size=12),
    st.lists(finite, min_size=6, max_size=6),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
)
def test_left_right_mirror_symmetry(dx, du, k1, k2):
    p = default_params()
    tr = trim_normal(p)
    x = tr.x + np.array(dx) * [5, 5, 5, 0.1, 0.1, 0.1, 0.3, 0.2, 0.5, 100, 100, 200]
    u = tr.u + np.array(du) * [0.2, 0.2, 0.1, 0.1, 0.1, 0.02]
    flip_x = np.array([1, -1, 1, -1, 1, -1, -1, 1, -1, 1, -1, 1.0])
    mu = u.copy()
    mu[[0, 1]] = u[[1, 0]]
    mu[[3, 4]] *= -1
    a = derivatives(x, u, p, (k1, k2))
    b = derivatives(x * flip_x, mu, p, (k2, k1))
    np.testing.assert_allclose(a * flip_x, b, rtol=1e-10, atol=1e-10)


@FAST
@given(st.floats(0.0, 9000.0), st.floats(0.25, 0.75))
def test_trim_converges_or_raises_the_documented_error(h, mach):
    p = default_params()
    try:
        tr = trim_normal(p, FlightCondition(altitude_m=h, mach=mach))
    except TrimError as exc:
        assert "outside" in str(exc) or "converge" in str(exc)
        return
    xdot = derivatives(tr.x, tr.u, p)
    assert np.max(np.abs(xdot[:6])) < 1e-8


@FAST
@given(st.floats(1000.0, 8000.0), st.floats(0.4, 0.6), st.lists(finite, min_size=18, max_size=18))
def test_linearization_matches_finite_differences(h, mach, d):
    p = default_params()
    tr = trim_normal(p, FlightCondition(altitude_m=h, mach=mach))
    lm = linearize(p, tr)
    dx = np.array(d[:12]) * 1e-4 * [10, 10, 10, 1, 1, 1, 1, 1, 1, 100, 100, 100]
    du = np.array(d[12:]) * 1e-4
    lin = lm.A @ dx + lm.B @ du
    nonlin = derivatives(tr.x + dx, tr.u + du, p) - derivatives(tr.x, tr.u, p)
    np.testing.assert_allclose(lin, nonlin, atol=1e-7 + 2e-3 * np.abs(nonlin).max())


@FAST
@given(st.integers(1, 40), st.integers(0, 2**31 - 1))
def test_batched_env_equals_single_envs(n, seed):
    import gymnasium as gym

    import fault_aircraft_env  # noqa: F401

    venv = gym.make_vec("FaultAircraft-v0", num_envs=n, max_episode_steps=30)
    vobs, _ = venv.reset(seed=seed)
    singles = [FaultAircraftEnv(episode_s=1.5) for _ in range(n)]
    sobs = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_array_equal(vobs, sobs)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        a = rng.uniform(-1, 1, (n, 6)).astype(np.float32)
        vobs, vr, *_ = venv.step(a)
        for i, e in enumerate(singles):
            o, r, *_ = e.step(a[i])
            np.testing.assert_array_equal(vobs[i], o)
            assert vr[i] == r


# --- hostile input -------------------------------------------------------------------------
junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
    st.lists(st.lists(st.floats(), max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=3),
)


@pytest.fixture(scope="module")
def live_env():
    env = FaultAircraftEnv()
    env.reset(seed=0)
    return env


@settings(max_examples=150, deadline=None)
@given(junk)
def test_step_fuzz_only_documented_errors(action):
    env = FaultAircraftEnv(episode_s=5.0)
    env.reset(seed=0)
    try:
        obs, r, _te, _tr, _info = env.step(action)
    except ValueError as exc:
        assert "action" in str(exc)
        return
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs) and math.isfinite(r)


@settings(max_examples=150, deadline=None)
@given(st.floats(-1e300, 1e300, allow_nan=False), st.integers(0, 5))
def test_huge_actions_never_break_the_physics(v, channel):
    env = FaultAircraftEnv(episode_s=5.0)
    env.reset(seed=1)
    a = np.zeros(6)
    a[channel] = v
    for _ in range(5):
        obs, r, te, *_ = env.step(a)
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        if te:
            break


options_junk = st.recursive(
    junk,
    lambda children: st.one_of(
        st.lists(children, max_size=3),
        st.dictionaries(
            st.sampled_from(
                [
                    "failure",
                    "initial",
                    "type",
                    "engine",
                    "onset_s",
                    "angle_deg",
                    "ramp_s",
                    "thrust_remaining",
                    "altitude_m",
                    "mach",
                    "heading_deg",
                    "x",
                ]
            ),
            children,
            max_size=4,
        ),
    ),
    max_leaves=8,
)


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.sampled_from(["failure", "initial", "bogus"]), options_junk, max_size=2))
def test_reset_options_fuzz_only_documented_errors(options):
    env = FaultAircraftEnv()
    try:
        obs, _info = env.reset(seed=0, options=options)
    except ValueError:  # FailureError, ParamsError are ValueErrors with a message
        return
    assert np.all(np.isfinite(obs))


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=400), st.integers(0, 6000))
def test_aircraft_file_fuzz(tmp_path_factory, blob, cut):
    from pathlib import Path

    good = (Path(__file__).parents[1] / "fault_aircraft_env" / "data" / "thesis_transport.toml").read_bytes()
    d = tmp_path_factory.mktemp("f")
    for content in (blob, good[:cut], good[:cut] + blob):
        f = d / "a.toml"
        f.write_bytes(content)
        with pytest.raises(ParamsError):
            load_params(f)


@pytest.mark.parametrize(
    "argv",
    [
        ["--workers", "0"],
        ["--episodes", "-3"],
        ["--policy", ""],
        ["--plots"],
        ["--seed", "x"],
        ["--suite", "/dev/null"],
        ["--failure", "[]x"],
        ["--policy", "lqr", "--failure", '{"type": "engine_out"}'],
    ],
)
def test_evaluate_cli_bad_arguments(argv, capsys):
    from fault_aircraft_env.agents import evaluate_cli as evaluate

    try:
        code = evaluate.main([*argv, "--no-progress"])
    except SystemExit as exc:  # argparse
        code = exc.code
    assert code == 2
    assert "error" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["--algo", "sac", "--total-timesteps", "x"],
        ["--algo", "sac", "--residual", "pid"],
        ["--algo", "sac", "--hyperparams", "noequals"],
        ["--algo", "ppo", "--env-kwargs", "[1, 2]"],
    ],
)
def test_train_cli_bad_arguments(argv, capsys, tmp_path):
    from fault_aircraft_env.agents import train_cli as train

    try:
        code = train.main([*argv, "--log-dir", str(tmp_path)])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    assert "error" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_soak_short():
    from benchmarks.soak import soak

    r = soak(steps=20_000, n_envs=32, seed=3)
    assert r["nonfinite"] == 0 and r["exceptions"] == 0, r["first_exception"]
    assert sum(r["terminations"].values()) > 0  # the random policies do crash: the checks ran
    assert r["rss_end_mb"] - r["rss_start_mb"] < 50.0


def test_results_survive_a_killed_writer(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from fault_aircraft_env.atomic import atomic_write_json

    target = tmp_path / "results.json"
    atomic_write_json(target, {"run": "previous"})
    code = (
        "import sys, time\nfrom fault_aircraft_env.atomic import atomic_open\n"
        f"with atomic_open({str(target)!r}) as fh:\n"
        '    fh.write(\'{"run": "new", "rows": [\')\n    fh.flush()\n    time.sleep(60)\n'
    )
    proc = subprocess.Popen([sys.executable, "-c", code])
    deadline = time.time() + 30
    while not list(tmp_path.glob(".results.json.*.tmp")) and time.time() < deadline:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert json.loads(target.read_text()) == {"run": "previous"}  # the old file is intact
    atomic_write_json(target, {"run": "next"})  # the next write clears the orphan
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]
