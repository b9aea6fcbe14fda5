"""The classical baselines fly the failed aircraft, with the bands
they achieve, tight enough that a regression fails."""

import math

import numpy as np
import pytest

from fault_aircraft_env.baselines import POLICIES, PolicyError, make_policy
from fault_aircraft_env.baselines.allocation import redistributed_pseudo_inverse
from fault_aircraft_env.baselines.lqr import design_lqr
from fault_aircraft_env.baselines.rollout import fly
from fault_aircraft_env.env import FaultAircraftEnv
from fault_aircraft_env.trim import trim_for_failures, trim_normal

THESIS_INIT = {"altitude_m": 4000.0, "mach": 0.5, "heading_deg": 0.0}
FAILURES = {
    "engine_out_left": {"type": "engine_out", "engine": 1, "onset_s": 10.0, "ramp_s": 5.0},
    "engine_out_right": {"type": "engine_out", "engine": 2, "onset_s": 10.0, "ramp_s": 5.0},
    "rudder_jam_2deg": {"type": "rudder_jam", "angle_deg": 2.0, "onset_s": 10.0},
    "elevator_jam_8deg": {"type": "elevator_jam", "angle_deg": 8.0, "onset_s": 10.0},
    "elevator_jam_0deg": {"type": "elevator_jam", "angle_deg": 0.0, "onset_s": 10.0},
}
# (max |h - h_ref| after onset [m]) achieved by lqr / sdre at the env's default settings
# (realistic actuators, 0.5 s detection delay), with ~50 % margin: measured 0.1, 0.6 /
# 0.5, 15.5 / 18.6 m
MAX_ALT_DEV_M = {"engine_out": 1.0, "rudder_jam": 2.0, "elevator_jam": 25.0}


def _flown(policy_name, failure, episode_s=100.0, **kw):
    env = FaultAircraftEnv(episode_s=episode_s, **kw)
    pol = make_policy(policy_name, env)
    return fly(env, pol, {"failure": failure, "initial": THESIS_INIT}), pol


@pytest.mark.slow
@pytest.mark.parametrize("policy", ["lqr", "lqr_soft_stab", "sdre", "mpc"])
@pytest.mark.parametrize("case", list(FAILURES))
def test_lqr_and_sdre_fly_every_thesis_failure(policy, case):
    h, _ = _flown(policy, FAILURES[case])
    info = h["info"]
    assert "termination" not in info, info.get("termination")
    assert h["t"][-1] == pytest.approx(100.0)
    ref = info["reference"]
    after = h["t"] > 10.0
    dh = h["x"][:, 11] - ref["altitude_m"]
    assert np.max(np.abs(dh[after])) < MAX_ALT_DEV_M[case.rsplit("_", 1)[0] if "engine" not in case else "engine_out"]
    # back at the references at the end: 0.5 m, 0.1 m/s, 0.1 deg; sideslip at most the
    # rudder-jam trim's 0.77 deg, bank at most the engine-out trim's 1.76 deg
    assert abs(dh[-1]) < 0.5
    assert abs(h["airspeed"][-1] - ref["airspeed_m_s"]) < 0.1
    assert abs(math.degrees(h["x"][-1, 8] - ref["heading"])) < 0.1
    assert abs(math.degrees(h["beta"][-1])) < 0.8
    assert abs(math.degrees(h["x"][-1, 6])) < 1.8


# INDI's bands at the same settings, with ~50 % margin (measured: 0.1, 0.1, 35 m; at the end
# heading 0.17 deg after an engine loss, sideslip 0.67 deg after the rudder jam)
INDI_MAX_ALT_DEV_M = {"engine_out": 0.5, "rudder_jam": 0.5, "elevator_jam": 55.0}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(FAILURES))
def test_indi_flies_every_thesis_failure(case):
    h, _ = _flown("indi", FAILURES[case])
    info = h["info"]
    assert "termination" not in info, info.get("termination")
    assert h["t"][-1] == pytest.approx(100.0)
    ref = info["reference"]
    dh = h["x"][:, 11] - ref["altitude_m"]
    kind = "engine_out" if "engine" in case else case.rsplit("_", 1)[0]
    assert np.max(np.abs(dh[h["t"] > 10.0])) < INDI_MAX_ALT_DEV_M[kind]
    assert abs(dh[-1]) < 0.5
    assert abs(h["airspeed"][-1] - ref["airspeed_m_s"]) < 0.2
    assert abs(math.degrees(h["x"][-1, 8] - ref["heading"])) < 0.25
    assert abs(math.degrees(h["beta"][-1])) < 0.8
    assert abs(math.degrees(h["x"][-1, 6])) < 1.8


def test_indi_actuator_model_is_the_plants_actuators():
    """INDI takes its increments from an onboard actuator model (the measured positions carry
    the sensors' bias); with the plant's own law it must follow the effectors exactly."""
    env = FaultAircraftEnv(turbulence="moderate")
    obs, _ = env.reset(seed=3, options={"failure": {"type": "engine_out", "engine": 2, "onset_s": 2.0}})
    pol = make_policy("indi", env)
    for _ in range(200):
        a, _ = pol.predict(obs)
        obs, *_ = env.step(a)
        np.testing.assert_allclose(pol._act[0], env.task.ACT[0], atol=1e-9)


def test_indi_drives_the_stabilizer_at_its_rate_after_an_elevator_jam():
    """The 1 deg/s stabilizer is the only pitch effector left: INDI's per-step bound is the
    command that moves it a full step through its lag, so it moves at its rate limit."""
    env = FaultAircraftEnv(episode_s=20.0)
    pol = make_policy("indi", env)
    h = fly(env, pol, {"failure": FAILURES["elevator_jam_8deg"], "initial": THESIS_INIT})
    ih = np.degrees(h["u"][:, 5])
    t = h["t"]
    window = (t > 10.6) & (t < 12.5)  # after the 0.5 s detection delay
    rate = np.abs(np.diff(ih[window])) / np.diff(t[window])
    assert np.median(rate) == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("side", ["left", "right"])
def test_indi_flies_a_wing_tip_loss_it_is_not_told_of(side):
    """Undetected damage: the rolling moment of 15 % of a wing's semi-span lost is in the measured
    angular acceleration, not in INDI's model; the aileron takes it (a trim needs 14 deg of its
    25), the rudder is never asked for roll. (A quarter of the span needs 32 deg: no trim there.)"""
    env = FaultAircraftEnv(episode_s=60.0)
    pol = make_policy("indi", env)
    spec = {"type": "wing_tip_loss", "side": side, "span_fraction": 0.15, "onset_s": 10.0}
    h = fly(env, pol, {"failure": spec, "initial": THESIS_INIT})
    assert "termination" not in h["info"]
    sign = -1.0 if side == "left" else 1.0
    assert -sign * math.degrees(h["u"][-1, 3]) > 10.0  # the aileron holds the damaged side up
    assert np.max(np.abs(np.degrees(h["x"][h["t"] > 10.0, 6]))) < 10.0


def test_unconstrained_mpc_is_the_lqr_of_its_design():
    """The terminal cost is the design's Riccati solution, so while no constraint binds the
    first move of the condensed QP is the LQR law of the same model, to the QP's tolerance.
    (In turbulence the throttles reach idle, which LQR's law ignores and MPC's QP does not.)"""
    from fault_aircraft_env.baselines.mpc import MPCPolicy

    env = FaultAircraftEnv()
    obs0, _ = env.reset(seed=2, options={"failure": {"type": "none"}, "initial": THESIS_INIT})
    mpc = MPCPolicy.for_env(env)
    lqr = make_policy("lqr", env)
    rng = np.random.default_rng(0)
    worst, moved = 0.0, 0.0
    for _ in range(20):  # small departures from the trim: errors, attitudes, rates, positions
        obs = obs0.copy()
        obs[:22] += rng.normal(0.0, 0.002, 22).astype(np.float32)
        start = np.array([False])
        a_mpc, _ = mpc.predict(obs, episode_start=start)
        a_lqr, _ = lqr.predict(obs, episode_start=start)
        worst = max(worst, float(np.max(np.abs(a_mpc - a_lqr))))
        moved = max(moved, float(np.max(np.abs(a_lqr))))
    assert moved > 0.01 and worst < 1e-6
    assert mpc.diagnostics[0] == {}  # every QP solved


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_mpc_qp_keeps_travel_and_rate_limits_when_they_bind(params, normal_trim, solver):
    from fault_aircraft_env.baselines.lqr import ALLOWED
    from fault_aircraft_env.baselines.mpc import MPCPolicy, condense

    env = FaultAircraftEnv()
    env.reset(seed=0, options={"initial": THESIS_INIT})
    pol = MPCPolicy.for_env(env, solver=solver)
    des = design_lqr(params, normal_trim, np.arange(6), 0.05, pol.lags, ALLOWED)
    step = pol.table[:, 2] * 0.05
    qp = condense(des, pol.horizon, pol.table[:, 0], pol.table[:, 1], step)
    xi0 = np.zeros(des.Ad.shape[0])
    xi0[9] = -150.0  # 150 m below the reference: a large pitch-up and throttle demand
    pol.diagnostics = [{}]
    pol._warm = [None]
    V = np.concatenate([pol._solve(0, des, xi0, np.zeros(6))])
    x = pol._warm[0]
    rates = qp.A @ x + qp.M @ xi0
    assert np.all(np.abs(rates) <= qp.r + 1e-6)
    assert np.all((x >= qp.v_lo - 1e-6) & (x <= qp.v_hi + 1e-6))
    assert np.any(np.abs(np.abs(rates) - qp.r) < 1e-6)  # some rate limit binds
    unconstrained = -des.K @ xi0
    assert not np.allclose(V, unconstrained, atol=1e-3)  # and the constrained move is not the LQR's


THESIS_ENV = {"ideal_actuators": True, "detection": "instant", "envelope_limits": False, "max_altitude_loss_m": None}


@pytest.mark.slow
@pytest.mark.parametrize("case", ["engine_out_left", "rudder_jam_2deg"])
def test_trim_survives_and_none_crashes_in_the_thesis_condition(case):
    # the thesis' assumptions: ideal actuators, the trim applied from the failure on
    h, pol = _flown("trim", FAILURES[case], episode_s=110.0, **THESIS_ENV)
    assert "termination" not in h["info"] and pol.diagnostics[0]["trim"] == "post-failure trim found"
    assert abs(h["x"][-1, 11] - 4000.0) < 100.0
    h, _ = _flown("none", FAILURES[case], episode_s=110.0, **THESIS_ENV)
    assert h["info"]["termination"] == "ground_impact"


def test_lqr_closed_loop_poles_are_stable(params):
    n = trim_normal(params)
    lags = FaultAircraftEnv().task._table[:, 3]
    for failure in [None, *FAILURES.values()]:
        if failure is None:
            tr, healthy = n, np.arange(6)
        else:
            pos = {}
            tr = trim_for_failures(params, None, failure, n.u, pos)
            fmask = np.zeros(6, bool)
            fmask[{"engine_out": failure.get("engine", 1) - 1, "rudder_jam": 4, "elevator_jam": 2}[failure["type"]]] = 1
            healthy = np.flatnonzero(~fmask)
        for lag in (None, lags):
            des = design_lqr(params, tr, healthy, 0.05, lag)
            # the heading integrator's pole pair may sit at the origin only to within 1e-6
            assert np.all(des.closed_loop_poles.real < 1e-6), (failure, des.closed_loop_poles.real.max())
            assert np.sum(des.closed_loop_poles.real < -1e-3) >= len(des.closed_loop_poles) - 1


def test_lqr_gains_equal_python_controls_dlqr(params, monkeypatch):
    """design_lqr calls scipy's DARE itself (python-control's import is slow); its gains and
    closed-loop poles must be python-control's dlqr's on the same discretised problem."""
    import control

    import fault_aircraft_env.baselines.lqr as lqr

    seen = []

    def recording(A, B, Q, R):
        seen.append((A, B, Q, R))
        return scipy_dare(A, B, Q, R)

    scipy_dare = lqr.solve_discrete_are
    monkeypatch.setattr(lqr, "solve_discrete_are", recording)
    n = trim_normal(params)
    lags = FaultAircraftEnv().task._table[:, 3]
    engine_out = trim_for_failures(params, None, FAILURES["engine_out_left"], n.u, {})
    for tr, healthy, lag in [(n, np.arange(6), lags), (engine_out, np.arange(1, 6), None)]:
        des = design_lqr(params, tr, healthy, 0.05, lag)
        K_ref, _S, E_ref = control.dlqr(*seen[-1], method="scipy")
        np.testing.assert_allclose(des.K, K_ref, rtol=1e-9, atol=1e-12 * np.abs(K_ref).max())
        poles_ref = np.log(np.asarray(E_ref, dtype=complex)) / 0.05
        np.testing.assert_allclose(np.sort_complex(des.closed_loop_poles), np.sort_complex(poles_ref), atol=1e-8)


def test_uncontrollable_design_names_the_effectors(params):
    # elevator and stabilizer only: nothing controls roll, yaw or speed
    with pytest.raises(PolicyError, match=r"uncontrollable with effectors \['de', 'ih'\]"):
        design_lqr(params, trim_normal(params), np.array([2, 5]), 0.05, None)


def test_allocation_is_exact_without_saturation_and_redistributes():
    rng = np.random.default_rng(0)
    B = rng.normal(size=(4, 6))
    v = rng.normal(size=4) * 0.1
    du, sat = redistributed_pseudo_inverse(B, v, -np.ones(6), np.ones(6), weights=rng.uniform(0.5, 2, 6))
    np.testing.assert_allclose(B @ du, v, atol=1e-12)
    assert not sat.any()
    # tight bounds on two effectors: they saturate, the others take over, demand still met
    lo, hi = -np.ones(6), np.ones(6)
    free = redistributed_pseudo_inverse(B, v, lo, hi)[0]
    big = np.argsort(-np.abs(free))[:2]
    lo[big] = -0.3 * np.abs(free[big])
    hi[big] = 0.3 * np.abs(free[big])
    du, sat = redistributed_pseudo_inverse(B, v, lo, hi)
    assert sat[big].all() and np.all(du >= lo - 1e-12) and np.all(du <= hi + 1e-12)
    np.testing.assert_allclose(B @ du, v, atol=1e-10)


def test_riccati_warm_start_and_lyapunov_match_the_schur_solvers():
    import control
    import scipy.linalg

    from fault_aircraft_env.baselines.sdre import _lyapunov, riccati

    rng = np.random.default_rng(3)
    n, m = 17, 4  # the SDRE design's size
    A = rng.normal(size=(n, n)) * 0.5
    B = rng.normal(size=(n, m))
    Q = np.diag(rng.uniform(0.1, 10.0, n))
    R = np.diag(rng.uniform(0.1, 10.0, m))
    F, C = A - 3.0 * np.eye(n), -Q
    np.testing.assert_allclose(_lyapunov(F, C), scipy.linalg.solve_continuous_lyapunov(F, C), rtol=1e-10, atol=1e-12)
    P_ref = np.asarray(control.care(A, B, Q, R)[0])
    assert np.allclose(riccati(A, B, Q, R), P_ref, rtol=1e-10)  # no warm start: the Schur method
    # warm start from the solution of a nearby A (as from the last SDRE step): Newton-Kleinman
    P_near = np.asarray(control.care(A + 1e-3 * rng.normal(size=(n, n)), B, Q, R)[0])
    P = riccati(A, B, Q, R, P_near)
    assert np.linalg.norm(P - P_ref) <= 1e-6 * np.linalg.norm(P_ref)  # rtol 1e-8: gains right to about 1e-7
    # a warm start that does not stabilise (-P_ref) falls back to the Schur method
    assert np.allclose(riccati(A, B, Q, R, -10 * P_ref), P_ref, rtol=1e-10)


def test_registry_and_bad_input():
    env = FaultAircraftEnv()
    assert set(POLICIES) == {
        "none",
        "trim",
        "lqr",
        "lqr_soft_stab",
        "sdre",
        "indi",
        "indi_prot",
        "mpc",
        "pca",
        "planner",
    }
    known = "indi, indi_prot, lqr, lqr_soft_stab, mpc, none, pca, planner, sdre, trim"
    with pytest.raises(PolicyError, match=f"unknown policy 'pid'; available: {known}"):
        make_policy("pid", env)
    for bad in (0.5, float("nan"), "30"):
        with pytest.raises(ValueError, match=f"stabilizer_restraint = {bad!r}: allowed is a finite number >= 1"):
            make_policy("lqr", env, stabilizer_restraint=bad)
    pol = make_policy("lqr", env)
    with pytest.raises(PolicyError, match=r"shape \(28,\)"):
        pol.predict(np.zeros(5))
    import gymnasium as gym

    with pytest.raises(PolicyError, match="fly FaultAircraft-v0 only"):
        make_policy("lqr", gym.make("Pendulum-v1"))


def test_policies_work_batched_and_with_sb3_evaluate_policy():
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(FaultAircraftEnv(episode_s=5.0))
    for name in POLICIES:
        pol = make_policy(name, env)
        mean, _ = evaluate_policy(pol, env, n_eval_episodes=2, deterministic=True, warn=False)
        assert mean == pytest.approx(100.0, abs=1.5)  # 5 s, before any failure: ~ full reward
    pol = make_policy("lqr", env)
    a, _ = pol.predict(np.zeros((3, 28), np.float32), episode_start=np.ones(3, bool))
    assert a.shape == (3, 6) and np.all(np.abs(a) <= 1)


def test_none_policy_is_the_zero_action():
    env = FaultAircraftEnv()
    obs, _ = env.reset(seed=0)
    a, _ = make_policy("none", env).predict(obs, episode_start=np.array([True]))
    np.testing.assert_allclose(a, 0.0, atol=1e-7)


@pytest.mark.slow
@pytest.mark.parametrize("angle_deg", [-7.0, -2.0, 4.0])
def test_sdre_flies_aileron_jams_without_asking_the_rudder_for_roll(angle_deg):
    """Before roll was dropped from SDRE's virtual axes with the aileron jammed, the allocation
    asked the rudder for roll acceleration, whose sideslip then rolled the aircraft the other
    way: SDRE lost every aileron jam of the hard suite (it put the rudder hard over ~3 s after
    the jam). Now it must fly them, level and on heading at the end (bank within 5 deg, heading
    within 1 deg: the jammed aileron's trim needs some bank and sideslip), as LQR does."""
    from fault_aircraft_env.baselines.sdre import virtual_rows

    assert virtual_rows(range(6)) == (0, 3, 4, 5) and virtual_rows([0, 1, 2, 4, 5]) == (0, 4, 5)
    failure = {"type": "aileron_jam", "angle_deg": angle_deg, "onset_s": 10.0}
    for name in ("lqr", "sdre"):
        h, _ = _flown(name, failure, episode_s=60.0)
        assert "termination" not in h["info"], (name, h["info"].get("termination"))
        ref = h["info"]["reference"]
        assert abs(h["x"][-1, 11] - ref["altitude_m"]) < 5.0
        assert abs(math.degrees(h["x"][-1, 8] - ref["heading"])) < 1.0
        assert abs(math.degrees(h["x"][-1, 6])) < 5.0


@pytest.mark.parametrize("name", ["lqr", "sdre"])
def test_sensor_noise_does_not_make_the_controllers_reidentify_a_jam(name):
    """A jammed surface is identified again only when it moves more than 0.1 deg or five
    sigma of its position sensor's noise. With a fixed 0.1 deg threshold, noise such as the
    hard suite's (0.01 of half the travel: 0.25 deg on the elevator; 0.5 deg here) made the
    controllers redesign at nearly every step: SDRE's Schur solves made a hard-suite
    episode 20x slower."""
    env = FaultAircraftEnv(sensor_noise=0.02)
    pol = make_policy(name, env)
    calls = []
    original = pol.on_detection
    pol.on_detection = lambda ctx, d, diag: (calls.append(ctx.t), original(ctx, d, diag))
    obs, _ = env.reset(seed=2, options={"failure": {"type": "elevator_jam", "angle_deg": 3.0, "onset_s": 1.0}})
    start = True
    for _ in range(400):  # 20 s, 19 of them with the elevator jammed
        a, _ = pol.predict(obs, episode_start=np.array([start]))
        start = False
        obs, _, te, _, info = env.step(a)
        assert not te, info.get("termination")
    # detection, then at most a re-identification or two while the surface still travels to the jam
    assert 1 <= len(calls) <= 3, calls


def _actions(name, failure, seconds, **env_kw):
    env = FaultAircraftEnv(**env_kw)
    pol = make_policy(name, env)
    obs, _ = env.reset(seed=3, options={"failure": failure, "initial": THESIS_INIT})
    out, detected_at = [], None
    for k in range(int(seconds / env.config.dt)):
        a, _ = pol.predict(obs, episode_start=np.array([k == 0]))
        out.append(a)
        obs, _, te, tr, _ = env.step(a)
        if detected_at is None and pol._ctx[0].t_detect is not None:
            detected_at = k  # the first action of the post-failure design
        assert not (te or tr)
    return np.array(out), detected_at


@pytest.mark.parametrize(
    "failure",
    [
        {"type": "rudder_jam", "angle_deg": 3.0, "onset_s": 2.0},
        {"type": "engine_out", "engine": 2, "onset_s": 2.0, "ramp_s": 1.0},
        {"type": "elevator_jam", "angle_deg": 2.0, "onset_s": 2.0},
    ],
)
def test_lqr_soft_stab_is_lqr_until_the_elevator_jams(failure):
    """lqr_soft_stab changes only the design without the elevator: on any other failure its
    commands are lqr's to the bit, and on an elevator jam they are lqr's until the detection.
    After it, the restrained stabilizer moves less than lqr's (in turbulence and noise)."""
    kw = {"turbulence": "moderate", "sensor_noise": 0.01}
    a, k_lqr = _actions("lqr", failure, 12.0, **kw)
    b, k_soft = _actions("lqr_soft_stab", failure, 12.0, **kw)
    assert k_lqr == k_soft is not None
    if failure["type"] != "elevator_jam":
        np.testing.assert_array_equal(a, b)
        return
    np.testing.assert_array_equal(a[:k_lqr], b[:k_lqr])  # the step of the detection acts on the new design
    travel = [np.abs(np.diff(x[k_lqr:, 5])).sum() for x in (a, b)]
    assert travel[1] < 0.5 * travel[0], travel


@pytest.mark.slow
def test_lqr_soft_stab_flies_hard_suite_elevator_jams_that_lqr_loses():
    """lqr, with the thesis' stabilizer weight, stalls after these hard-suite elevator jams
    (hard-021: a 14.8 deg jam at 4524 m, Mach 0.41; hard-042: a -0.25 deg jam at 7157 m,
    Mach 0.48; both in severe turbulence); the open-loop trim survives both, and so must
    lqr_soft_stab."""
    from fault_aircraft_env.evaluation import run_suite
    from fault_aircraft_env.suites import load_suite

    suite = load_suite("hard")
    suite = dict(suite, scenarios=[sc for sc in suite["scenarios"] if sc["id"] in ("hard-021", "hard-042")])
    rows = run_suite(["lqr", "lqr_soft_stab"], suite, make_policy)
    assert [r["termination"] for r in rows["lqr"]] == ["stall", "stall"]
    assert [r["survived"] for r in rows["lqr_soft_stab"]] == [True, True]


#: offsets of one unit on each of INDI's references (``indi.REFERENCE_LABELS``), SI and radians
_REFERENCE_UNIT = np.array([0.2, 0.1, 0.1, math.radians(10.0), math.radians(3.0), 0.5])


class _Offset:
    """``indi`` with one constant offset on its references (``set_reference``) every decision."""

    def __init__(self, env, offset):
        self.pol = make_policy("indi", env)
        self.offset = np.asarray(offset, dtype=float)[None, :]

    def predict(self, obs, episode_start=None, deterministic=True):
        self.pol.set_reference(self.offset)
        return self.pol.predict(obs, episode_start=episode_start)


def test_indi_reference_offsets_move_each_reference_they_name_and_zero_is_indi():
    """A constant offset on one reference, 10 s of calm flight: the bank, height and airspeed
    move the way it asks (10 deg of bank; 3 deg of flight path and 0.5 m/s^2 over the 10 s),
    never past it, and at least 40 % of the bank (the heading loop leans against it) and a
    quarter of the others (the lags of the loops between); a zero offset flies as ``indi`` to
    the bit."""
    from fault_aircraft_env.baselines.indi import REFERENCE_LABELS

    env = FaultAircraftEnv(episode_s=10.0)
    opts = {"failure": {"type": "none"}, "initial": THESIS_INIT}
    plain = fly(env, make_policy("indi", env), opts)
    np.testing.assert_array_equal(fly(env, _Offset(env, np.zeros(6)), opts)["u"], plain["u"])
    end = plain["t"][-1]

    def moved(channel: str) -> dict:
        k = REFERENCE_LABELS.index(channel)
        h = fly(env, _Offset(env, _REFERENCE_UNIT * np.eye(6)[k]), opts)
        assert "termination" not in h["info"]
        return h

    phi = moved("phi_cmd")["x"][-1, 6] - plain["x"][-1, 6]
    assert 0.4 * _REFERENCE_UNIT[3] < phi <= _REFERENCE_UNIT[3]
    climb = moved("gamma_cmd")["x"][-1, 11] - plain["x"][-1, 11]  # metres gained over the run
    V = plain["airspeed"][-1]
    assert 0.25 * V * math.sin(_REFERENCE_UNIT[4]) * end < climb < V * math.sin(_REFERENCE_UNIT[4]) * end
    dV = moved("vdot_cmd")["airspeed"][-1] - plain["airspeed"][-1]
    assert 0.25 * _REFERENCE_UNIT[5] * end < dV < _REFERENCE_UNIT[5] * end
    with pytest.raises(ValueError, match=r"\(n_envs, 6\).*got shape \(6,\)"):
        make_policy("indi", env).set_reference(np.zeros(6))
    with pytest.raises(ValueError, match=r"must be finite; got \[nan\]"):
        make_policy("indi", env).set_reference(np.array([[0, 0, 0, np.nan, 0, 0]]))


def test_indi_prot_is_indi_below_its_protection_angle_and_keeps_the_stall_margin_in_gusts():
    """Away from its protection angle the limiter never binds: after the thesis' engine loss
    (alpha about 4 deg) ``indi_prot`` commands what ``indi`` does, to the bit. In severe
    turbulence at a slow start (hard-014 without its failure: Mach 0.36 at 2500 m) ``indi``
    holds its altitude into a stall; the limiter gives the altitude up instead and the
    aircraft flies the 90 s."""
    from fault_aircraft_env.agents.evaluation import evaluate
    from fault_aircraft_env.suites import load_suite

    env = FaultAircraftEnv(episode_s=30.0)
    opts = {"failure": {"type": "engine_out", "engine": 1, "onset_s": 5.0}, "initial": THESIS_INIT}
    plain = fly(env, make_policy("indi", env), opts)
    assert np.degrees(plain["alpha"]).max() < 6.0
    np.testing.assert_array_equal(fly(env, make_policy("indi_prot", env), opts)["u"], plain["u"])

    hard = load_suite("hard")
    one = {**hard, "scenarios": [sc for sc in hard["scenarios"] if sc["id"] == "hard-014"]}
    rows = evaluate(one, "indi,indi_prot", without_failures=True, baseline="").episodes
    assert rows["indi"][0]["termination"] == "stall"
    assert rows["indi_prot"][0]["survived"] and rows["indi_prot"][0]["steps"] == 1800


def test_indi_prot_constants_are_a_setting_of_the_grid_they_were_chosen_from(capsys):
    """docs/baselines.md says ``tune_indi.py --grid protection`` is the grid the limiter's
    constants come from: they must be one of its settings, and the script refuses to tune on
    a suite the docs report."""
    from script_loader import load_script

    from fault_aircraft_env.baselines.indi import PROTECTION

    tune = load_script("scripts/tune_indi.py")
    assert PROTECTION in tune.PROTECTION_GRID and {} in tune.PROTECTION_GRID
    with pytest.raises(SystemExit):
        tune.main(["--grid", "protection", "--suites", "hard"])
    assert "'hard' is not a validation suite" in capsys.readouterr().err


def test_the_privileged_planner_survives_what_none_loses_and_refuses_a_copy_of_the_env():
    from fault_aircraft_env.baselines import PRIVILEGED
    from fault_aircraft_env.baselines.planner import PlannerPolicy

    jam = {"failure": {"type": "rudder_jam", "angle_deg": 5.0, "onset_s": 1.0}}
    env = FaultAircraftEnv(episode_s=15.0)
    lost = fly(env, make_policy("none", env), jam, seed=3)
    assert lost["info"]["termination"] == "attitude"  # uncontrolled, the jam rolls it over
    planner = make_policy("planner", env)
    assert isinstance(planner, PlannerPolicy) and planner.privileged and "planner" in PRIVILEGED
    flown = fly(env, planner, jam, seed=3)
    assert "termination" not in flown["info"] and flown["t"][-1] == pytest.approx(15.0)
    assert planner.diagnostics[0]["planner"] == "planning about the post-failure trim"
    again = fly(env, make_policy("planner", env), jam, seed=3)  # its samples come from its own seed
    np.testing.assert_array_equal(again["x"], flown["x"])
    with pytest.raises(PolicyError, match="privileged"):
        PlannerPolicy.for_env(object())
