"""FaultAircraft-v0: API conformance, determinism, batching, termination and bad input."""

import math
import pickle
import re
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import fault_aircraft_env
from fault_aircraft_env.env import FaultAircraftEnv
from fault_aircraft_env.failures import SPEC_KEYS, FailureError
from fault_aircraft_env.state import X
from fault_aircraft_env.task import O_FDI, O_POS
from fault_aircraft_env.vector_env import FaultAircraftVectorEnv

THESIS_INIT = {"altitude_m": 4000.0, "mach": 0.5, "heading_deg": 0.0}
NO_FAILURE = {"failure": {"type": "none"}}


def test_make_with_and_without_import():
    env = gym.make("fault_aircraft_env:FaultAircraft-v0")
    assert env.spec.max_episode_steps == 1200
    assert env.observation_space.shape == (28,) and env.action_space.shape == (6,)
    assert env.action_space.dtype == np.float32 and np.all(env.action_space.low == -1)
    env2 = gym.make("FaultAircraft-v0")
    assert env2.unwrapped.dt == pytest.approx(0.05)


def test_gymnasium_and_sb3_checkers_pass_without_warnings():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("FaultAircraft-v0").unwrapped, skip_render_check=True)
        sb3_check_env(FaultAircraftEnv(), warn=True)
        check_env(gym.make("FaultAircraft-v0", render_mode="rgb_array").unwrapped)


def _rollout(env, seed, n, action_seed=1, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(action_seed)
    out = [obs]
    rewards = []
    for _ in range(n):
        a = (0.05 * rng.standard_normal(6)).astype(np.float32)
        obs, r, te, tr, _info = env.step(a)
        out.append(obs)
        rewards.append(r)
        if te or tr:
            obs, _ = env.reset()
            out.append(obs)
    return np.array(out), np.array(rewards)


def test_same_seed_bit_identical():
    kw = {"turbulence": "moderate", "sensor_noise": 0.02, "sensor_bias": 0.01}
    a = _rollout(FaultAircraftEnv(**kw), 123, 400)
    b = _rollout(FaultAircraftEnv(**kw), 123, 400)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    c = _rollout(FaultAircraftEnv(**kw), 124, 400)
    assert not np.array_equal(a[0][:50], c[0][:50])


@pytest.mark.parametrize("mode", list(gym.vector.AutoresetMode))
def test_batched_equals_single_envs(mode):
    """Bit for bit, in each of Gymnasium's autoreset modes, with turbulence and noise (drawn
    per sub-env from its own generator) and episodes that end and restart."""
    AutoresetMode = gym.vector.AutoresetMode
    n, steps, seed = 4, 260, 7
    kw = {"turbulence": "light", "sensor_noise": 0.01}
    venv = gym.make_vec("FaultAircraft-v0", num_envs=n, max_episode_steps=100, autoreset_mode=mode, **kw)
    assert isinstance(venv, gym.vector.VectorEnv)
    assert venv.autoreset_mode == mode and venv.metadata["autoreset_mode"] == mode
    singles = [gym.wrappers.TimeLimit(FaultAircraftEnv(**kw), 100) for _ in range(n)]
    vobs, _ = venv.reset(seed=seed)
    sobs = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_array_equal(vobs, sobs)
    rng = np.random.default_rng(0)
    n_done = 0
    pending = np.zeros(n, bool)  # NEXT_STEP: the sub-env resets at its next step
    for _ in range(steps):
        acts = (0.3 * rng.standard_normal((n, 6))).astype(np.float32)
        vobs, vr, vte, vtr, vinfo = venv.step(acts)
        for i, e in enumerate(singles):
            if pending[i]:
                o, _ = e.reset()
                assert (vr[i], vte[i], vtr[i]) == (0.0, False, False)
                np.testing.assert_array_equal(vobs[i], o)
                pending[i] = False
                continue
            o, r, te, tr, _info = e.step(acts[i])
            assert (te, tr) == (bool(vte[i]), bool(vtr[i]))
            assert r == vr[i]
            if te or tr:
                n_done += 1
                if mode == AutoresetMode.SAME_STEP:
                    np.testing.assert_array_equal(vinfo["final_obs"][i], o)
                    o, _ = e.reset()
                elif mode == AutoresetMode.NEXT_STEP:
                    pending[i] = True
            np.testing.assert_array_equal(vobs[i], o)
        if mode == AutoresetMode.DISABLED and (vte | vtr).any():  # the user resets the finished ones
            mask = vte | vtr
            vobs, _ = venv.reset(options={"reset_mask": mask})
            for i in np.flatnonzero(mask):
                np.testing.assert_array_equal(vobs[i], singles[i].reset()[0])
    assert n_done >= n * 2  # autoreset was exercised


def test_observations_stay_in_space_and_rewards_in_bounds():
    env = FaultAircraftEnv(turbulence="severe", sensor_noise=0.05, sensor_bias=0.05)
    penalty = env.config.penalty
    rng = np.random.default_rng(5)
    env.reset(seed=5)
    for _ in range(3000):
        obs, r, te, tr, _ = env.step(rng.uniform(-1, 1, 6).astype(np.float32))
        assert env.observation_space.contains(obs)
        assert 0.0 <= r <= 1.0 or (te and r == -penalty)
        if te or tr:
            env.reset()


def test_pickle_round_trip_continues_identically():
    env = FaultAircraftEnv(turbulence="light")
    env.reset(seed=3)
    for _ in range(50):
        env.step(np.full(6, 0.01, np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = np.full(6, -0.02, np.float32)
    for _ in range(50):
        o1 = env.step(a)
        o2 = clone.step(a)
        np.testing.assert_array_equal(o1[0], o2[0])
        assert o1[1] == o2[1]


def _until_termination(action, options, steps=2400, **kw):
    env = FaultAircraftEnv(**kw)
    env.reset(seed=0, options=options)
    for _ in range(steps):
        _, r, te, _, info = env.step(np.asarray(action, np.float32))
        if te:
            assert r == -env.config.penalty and info["reward_terms"]["crash"] == r
            return info["termination"], info["t"]
    return None, info["t"]


@pytest.mark.parametrize(
    ("action", "options", "kw", "reason"),
    [
        ([0, 0, -1, 0, 0, 0], NO_FAILURE, {}, "stall"),
        ([0, 0, -0.3, 0, 0, 0], {**NO_FAILURE, "initial": {"mach": 0.7, "altitude_m": 3000.0}}, {}, "load_factor"),
        ([1, 1, 0, 0, 0, 0], {**NO_FAILURE, "initial": {"mach": 0.76, "altitude_m": 3000.0}}, {}, "overspeed"),
        ([0, 0, 0, 0.3, 0, 0], NO_FAILURE, {}, "attitude"),
        (
            [0, 0, 0.02, 0, 0, 0],
            {**NO_FAILURE, "initial": {"altitude_m": 300.0}},
            {"max_altitude_loss_m": None},
            "ground_impact",
        ),
        (
            [0] * 6,
            {"failure": {"type": "engine_out", "engine": 1, "onset_s": 5.0}},
            {"max_altitude_loss_m": 200.0, "envelope_limits": False},
            "altitude_loss",
        ),
    ],
)
def test_each_termination_reason_can_be_provoked(action, options, kw, reason):
    assert _until_termination(action, options, **kw)[0] == reason


def _crossing(action, options, **kw):
    """The info of the step an episode ends on, and of the one before it."""
    env = FaultAircraftEnv(**kw)
    _, info = env.reset(seed=0, options=options)
    for _ in range(2400):
        before = info
        _, _, te, _, info = env.step(np.asarray(action, np.float32))
        if te:
            return before, info
    raise AssertionError("the episode did not end")


@pytest.mark.parametrize(
    ("action", "options", "reason", "value", "limit"),
    [  # each limit moved the margin's fraction of its distance towards level flight
        (
            [0, 0, 0, 0.3, 0, 0],
            NO_FAILURE,
            "attitude",
            lambda i: abs(i["state"][X.phi]),
            lambda m: (1 - m) * math.pi / 3,
        ),
        (
            [0, 0, -0.3, 0, 0, 0],
            {**NO_FAILURE, "initial": {"mach": 0.7, "altitude_m": 3000.0}},
            "load_factor",
            lambda i: i["nz"],
            lambda m: 1 + (1 - m) * 1.5,
        ),
        (
            [1, 1, 0, 0, 0, 0],
            {**NO_FAILURE, "initial": {"mach": 0.7, "altitude_m": 3000.0}},
            "overspeed",
            lambda i: i["airspeed"],  # from 230 m/s, inside both limits
            lambda m: 155 + (1 - m) * 95,
        ),
        ([0, 0, -1, 0, 0, 0], NO_FAILURE, "stall", lambda i: i["alpha"], lambda m: (1 - m) * math.radians(14)),
    ],
)
def test_the_episode_ends_where_the_documented_limit_is(action, options, reason, value, limit):
    before, end = _crossing(action, options)
    assert end["termination"] == reason
    assert value(before) <= limit(0.0) < value(end)
    with pytest.raises(ValueError, match="envelope_margin"):  # an option that left the env (docs/experiments.md)
        FaultAircraftEnv(envelope_margin=0.1)


def test_underspeed_and_nonfinite_terminations():
    env = FaultAircraftEnv()
    env.reset(seed=0, options=NO_FAILURE)
    env.unwrapped.task.X[0, :3] *= 55.0 / 162.0  # a sudden speed loss, same alpha
    assert env.step(np.zeros(6, np.float32))[4]["termination"] in ("underspeed", "stall")
    env.reset(seed=0, options=NO_FAILURE)
    env.unwrapped.task.X[0, 2] = np.nan  # a blown-up state ends the episode, never raises
    obs, _, te, _, info = env.step(np.zeros(6, np.float32))
    assert te and info["termination"] == "nonfinite" and np.all(np.isfinite(obs))


@pytest.mark.parametrize(
    ("failure", "expected_s"),
    [
        ({"type": "engine_out", "engine": 1, "onset_s": 10.0, "ramp_s": 5.0}, 46.2),
        ({"type": "engine_out", "engine": 2, "onset_s": 10.0, "ramp_s": 5.0}, 46.2),  # mirror image
        ({"type": "rudder_jam", "angle_deg": 2.0, "onset_s": 10.0}, 35.1),
    ],
)
def test_thesis_scenarios_through_reset_options(failure, expected_s):
    # docs/aircraft.md reference run at dt = 0.02 s; the env's 0.05 s steps stay within 0.15 s
    reason, t = _until_termination(
        [0] * 6,
        {"failure": failure, "initial": THESIS_INIT},
        steps=3000,
        episode_s=150.0,
        ideal_actuators=True,
        envelope_limits=False,
        max_altitude_loss_m=None,
    )
    assert reason == "ground_impact"
    assert t - 10.0 == pytest.approx(expected_s, abs=0.15)


def test_info_carries_truth_and_detection_is_delayed():
    env = FaultAircraftEnv(detection="delayed", detection_delay_s=0.5)
    _, info = env.reset(seed=0, options={"failure": {"type": "rudder_jam", "angle_deg": 2.0, "onset_s": 1.0}})
    given = {"type": "rudder_jam", "angle_deg": pytest.approx(2.0), "onset_s": 1.0}
    nothing = {k: None for k in SPEC_KEYS if k not in given}  # uniform spec keys
    assert info["failure"] == [given | nothing]
    assert info["recoverable"] and info["state"].shape == (12,)
    flags = []
    for _ in range(40):
        obs, _, _, _, info = env.step(np.zeros(6, np.float32))
        flags.append((info["t"], obs[O_FDI + 4], info["failure_active"]))
    detected = [t for t, f, _ in flags if f == 1.0]
    assert detected[0] == pytest.approx(1.5, abs=1e-9)  # onset + delay
    assert next(t for t, _, a in flags if a) == pytest.approx(1.0, abs=1e-9)
    # the jammed rudder reached 2 deg through its 0.05 s lag: exp(-1 s / 0.05 s) of the way left
    assert math.degrees(info["effectors"][4]) == pytest.approx(2.0, abs=1e-7)
    env_none = FaultAircraftEnv(detection="none")
    env_none.reset(seed=0, options={"failure": {"type": "rudder_jam", "angle_deg": 2.0, "onset_s": 0.1}})
    assert all(env_none.step(np.zeros(6, np.float32))[0][O_FDI:].sum() == 0 for _ in range(20))


def test_unrecoverable_scenario_is_labelled():
    env = FaultAircraftEnv()
    _, info = env.reset(seed=0, options={"failure": {"type": "rudder_jam", "angle_deg": 25.0, "onset_s": 5.0}})
    assert info["recoverable"] is False and "outside its travel" in info["recoverable_reason"]


def test_zero_action_holds_trim_before_failure():
    env = FaultAircraftEnv()
    obs0, _ = env.reset(seed=1, options=NO_FAILURE)
    for _ in range(200):
        obs, r, *_ = env.step(np.zeros(6, np.float32))
    assert r == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(obs[:O_POS], obs0[:O_POS], atol=1e-4)


@pytest.mark.parametrize(
    ("action", "message"),
    [
        ([np.nan, 0, 0, 0, 0, 0], "NaN or inf at index [0]"),
        ([0, 0, np.inf, 0, 0, 0], "NaN or inf at index [2]"),
        ([0, 0, 0], "shape (6,)"),
        (["a"] * 6, "real numeric array"),
        (np.zeros(6, dtype=complex), "real numeric array"),
    ],
)
def test_bad_actions_raise_clear_errors(action, message):
    env = FaultAircraftEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError) as exc:
        env.step(action)
    assert message in str(exc.value)


def test_huge_actions_are_clipped():
    env = FaultAircraftEnv()
    env.reset(seed=0, options=NO_FAILURE)
    obs, *_ = env.step(np.full(6, 1e30))
    assert np.all(np.isfinite(obs))


@pytest.mark.parametrize(
    ("options", "error", "message"),
    [
        ({"failure": {"type": "engine_out", "engine": 3}}, FailureError, "allowed engines are 1 (left) and 2 (right)"),
        ({"failure": {"type": "teleport"}}, FailureError, "allowed types"),
        ({"failure": {"type": "rudder_jam", "angle_deg": 99}}, FailureError, "outside the rudder's travel"),
        ({"initial": {"altitude_m": "high"}}, ValueError, "options['initial']['altitude_m']"),
        ({"initial": {"speed": 3}}, ValueError, "unknown key(s) ['speed']"),
        ({"initial": {"mach": 0.8, "altitude_m": 3000.0}}, ValueError, "outside the envelope"),
        ({"fail": {}}, ValueError, "unknown reset option(s) ['fail']"),
    ],
)
def test_bad_reset_options(options, error, message):
    env = FaultAircraftEnv()
    with pytest.raises(error) as exc:
        env.reset(seed=0, options=options)
    assert message in str(exc.value)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"detection": "psychic"}, "detection = 'psychic'"),
        ({"failure_types": ("engine_out", "meteor")}, "failure type 'meteor' is unknown"),
        ({"turbulence": "extreme"}, "turbulence = 'extreme'"),
        ({"w_altitude": 0.9}, "must sum to at most 1"),
        ({"control_hz": 0.0}, "control_hz"),
        ({"aircraft": "/nonexistent.toml"}, "does not exist"),
        # these passed make and raised at some later reset, or were taken for True
        ({"jam_range_deg": {"rudder": (-40.0, 40.0)}}, "reaches beyond the rudder's travel [-30, 30] deg"),
        ({"engine_ramp_s": -5.0}, "engine_ramp_s = -5.0 must be a finite number of seconds >= 0"),
        ({"onset_range_s": (0.0, math.inf)}, "onset_range_s = (0.0, inf) must be (low, high)"),
        ({"failure_types": ()}, "failure_types = () is empty"),
        ({"ideal_actuators": "false"}, "ideal_actuators = 'false' must be a boolean"),
        ({"envelope_limits": "false"}, "envelope_limits = 'false' must be a boolean"),
        ({"substep_s": 0}, "substep_s = 0 must be in (0, 0.05]"),
        ({"sensor_noise": "0.1"}, "sensor_noise = '0.1' must be a number"),
        ({"altitude_range_m": ("3500", 4500.0)}, "altitude_range_m = ('3500', 4500.0) must be a (low, high) pair"),
        ({"colour": "red"}, "unknown env setting(s) ['colour']; allowed: aircraft, control_hz"),
    ],
)
def test_bad_constructor_arguments(kw, message):
    with pytest.raises(ValueError) as exc:
        FaultAircraftEnv(**kw)
    assert message in str(exc.value)


@pytest.mark.parametrize(("hz", "substeps"), [(20.0, 1), (40.0, 1), (30.0, 1), (10.0, 2), (1.0, 20)])
def test_the_default_rk4_step_is_the_longest_up_to_50_ms_that_divides_the_decision(hz, substeps):
    """substep_s=None (the default): a decision rate of 40 Hz is one 0.025 s step, 10 Hz two
    0.05 s steps; an explicit step the decision does not divide is refused."""
    cfg = FaultAircraftEnv(control_hz=hz).config
    assert cfg.n_substeps == substeps
    assert cfg.rk4_step_s * substeps == pytest.approx(1.0 / hz, rel=1e-12)
    assert cfg.rk4_step_s <= 0.05 + 1e-12
    with pytest.raises(ValueError, match="must divide the control step"):
        FaultAircraftEnv(control_hz=hz, substep_s=0.7 / hz / substeps)


def test_bad_settings_fail_at_make_for_both_envs():
    with pytest.raises(ValueError, match="engine_ramp_s"):
        gym.make("FaultAircraft-v0", engine_ramp_s=-5.0)
    with pytest.raises(ValueError, match="engine_ramp_s"):
        gym.make_vec("FaultAircraft-v0", num_envs=2, engine_ramp_s=-5.0)


def test_a_failed_reset_leaves_the_env_exactly_as_it_was():
    """A start with no cruise trim (100 m at Mach 0.2 needs alpha 20 deg) fails in reset. Before,
    the new failure was already written: the old episode flew on with it while info reported none."""
    bad = {"failure": {"type": "rudder_jam", "angle_deg": 2.0}, "initial": {"altitude_m": 100.0, "mach": 0.2}}
    env = FaultAircraftEnv()
    env.reset(seed=3, options={"failure": {"type": "none"}})
    for _ in range(5):
        env.step(np.zeros(6))
    before = (env.task.X.copy(), env.task.FAULT.copy(), env.np_random.bit_generator.state, env.task.info_one(0))
    with pytest.raises(ValueError, match="no cruise trim at h = 100 m"):
        env.reset(seed=4, options=bad)
    assert np.array_equal(env.task.X, before[0]) and np.array_equal(env.task.FAULT, before[1], equal_nan=True)
    assert env.np_random.bit_generator.state == before[2] and env.task.info_one(0)["failure"] == []
    twin = FaultAircraftEnv()
    twin.reset(seed=3, options={"failure": {"type": "none"}})
    for _ in range(5):
        twin.step(np.zeros(6))
    for _ in range(20):  # and it flies on exactly as an env that never saw the bad reset
        a = env.np_random.uniform(-0.1, 0.1, 6)
        assert twin.np_random.uniform(-0.1, 0.1, 6).tolist() == a.tolist()
        assert env.step(a)[0].tolist() == twin.step(a)[0].tolist()
    # the vector env: one bad sub-env of four, and none of them resets
    venv = FaultAircraftVectorEnv(4)
    venv.reset(seed=0)
    venv.step(np.zeros((4, 6)))
    X, states = venv.task.X.copy(), [g.bit_generator.state for g in venv._rngs]
    with pytest.raises(ValueError, match="no cruise trim"):
        venv.reset(seed=9, options={"envs": [None, None, bad, None]})
    assert np.array_equal(venv.task.X, X) and [g.bit_generator.state for g in venv._rngs] == states


def test_render_rgb_array_headless():
    env = FaultAircraftEnv(render_mode="rgb_array")
    env.reset(seed=0, options={"failure": {"type": "engine_out", "engine": 1, "onset_s": 0.5}})
    for _ in range(30):
        env.step(np.zeros(6, np.float32))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
    assert img.std() > 10  # something is drawn
    human = FaultAircraftEnv(render_mode="human")
    human.reset(seed=0)
    human.step(np.zeros(6, np.float32))
    assert human.render() is None


def test_vector_env_seeds_and_per_env_options():
    venv = gym.make_vec("FaultAircraft-v0", num_envs=3)
    opts = {
        "envs": [
            {"failure": {"type": "none"}},
            {"failure": {"type": "rudder_jam", "angle_deg": 2.0, "onset_s": 1.0}},
            {"failure": {"type": "engine_out", "engine": 2, "onset_s": 1.0}},
        ]
    }
    _, info = venv.reset(seed=0, options=opts)
    assert info["failure"][0] == [] and info["failure"][1][0]["type"] == "rudder_jam"
    with pytest.raises(ValueError, match="NaN or inf"):
        venv.step(np.full((3, 6), np.nan, np.float32))
    with pytest.raises(ValueError, match="list of 3"):
        venv.reset(options={"envs": [{}]})


def test_episode_length_is_consistent_everywhere():
    env = FaultAircraftEnv(episode_s=2.0)
    env.reset(seed=0, options=NO_FAILURE)
    flags = [env.step(np.zeros(6, np.float32))[3] for _ in range(40)]
    assert flags.index(True) == 39  # 2 s at 20 Hz, truncated by the env itself
    wrapped = fault_aircraft_env.make(episode_s=110.0)
    assert wrapped.spec.max_episode_steps == 2200
    venv = fault_aircraft_env.make_vec(2, episode_s=3.0)
    assert venv.max_episode_steps == 60
    # the helper passes the vector env's own keywords on (it once took them for env settings)
    venv = fault_aircraft_env.make_vec(2, episode_s=3.0, autoreset_mode="SameStep")
    assert venv.max_episode_steps == 60 and venv.autoreset_mode == gym.vector.AutoresetMode.SAME_STEP
    assert fault_aircraft_env.make_vec(2, max_episode_steps=30).max_episode_steps == 30
    # gym.make_vec passes the registered 1200 steps; episode_s still ends a shorter episode, as
    # the single env's own truncation does (it once ran on to 1200)
    venv = gym.make_vec("FaultAircraft-v0", num_envs=2, episode_s=2.0)
    venv.reset(seed=0, options=NO_FAILURE)
    flags = [venv.step(np.zeros((2, 6), np.float32))[3] for _ in range(40)]
    assert [bool(f.all()) for f in flags].index(True) == 39
    # and what training builds runs the whole episode_s (the hard task's 90 s were cut at 60 s)
    from fault_aircraft_env.agents.vec_env import make_sb3_vec_env

    assert make_sb3_vec_env(1, {"episode_s": 90.0}).venv.max_episode_steps == 1800


def test_cleanrl_style_vector_wrapper_stack_runs_on_the_native_env():
    """Gymnasium 1.x's vector observation wrappers refuse SAME_STEP autoreset; the native env's
    default is NEXT_STEP, as Gymnasium's, so CleanRL's usual stack wraps it directly."""
    from gymnasium.wrappers import vector as vw

    envs = gym.make_vec("FaultAircraft-v0", num_envs=4, max_episode_steps=30)
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    envs = vw.RecordEpisodeStatistics(envs)
    envs = vw.ClipAction(envs)
    envs = vw.NormalizeObservation(envs)
    envs = vw.TransformObservation(envs, lambda o: np.clip(o, -10, 10))
    envs = vw.DtypeObservation(envs, np.float64)
    envs = vw.NormalizeReward(envs, gamma=0.99)
    envs = vw.TransformReward(envs, lambda r: np.clip(r, -10, 10))
    obs, _ = envs.reset(seed=0)
    finished, lengths = 0, []
    for _ in range(70):  # two episode ends per sub-env
        obs, r, te, tr, info = envs.step(envs.action_space.sample())
        assert obs.dtype == np.float64 and np.all(np.abs(obs) <= 10) and np.all(np.abs(r) <= 10)
        finished += int((te | tr).sum())
        if "episode" in info:
            lengths += info["episode"]["l"][info["_episode"]].tolist()
    assert finished >= 8 and len(lengths) == finished and max(lengths) <= 30


def test_the_sb3_adapter_needs_same_step_autoreset():
    from fault_aircraft_env.agents.vec_env import FaultAircraftSB3VecEnv, make_sb3_vec_env

    assert make_sb3_vec_env(2).venv.autoreset_mode == gym.vector.AutoresetMode.SAME_STEP
    with pytest.raises(ValueError, match="SB3 needs autoreset_mode=SAME_STEP"):
        FaultAircraftSB3VecEnv(gym.make_vec("FaultAircraft-v0", num_envs=2))
    with pytest.raises(ValueError, match="autoreset_mode = 'sometimes': allowed NEXT_STEP"):
        gym.make_vec("FaultAircraft-v0", num_envs=2, autoreset_mode="sometimes")


def test_threaded_kernel_equals_single_envs():
    """At n >= PARALLEL_MIN_BATCH the batch runs on numba threads; rewards and termination
    codes are stored from each thread, and must equal the single envs' (once they were lost)."""
    from fault_aircraft_env.simulate import PARALLEL_MIN_BATCH

    n = PARALLEL_MIN_BATCH
    venv = FaultAircraftVectorEnv(n, turbulence="moderate", autoreset_mode="SameStep")
    singles = [FaultAircraftEnv(turbulence="moderate") for _ in range(n)]
    np.testing.assert_array_equal(venv.reset(seed=11)[0], [e.reset(seed=11 + i)[0] for i, e in enumerate(singles)])
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(100):
        a = rng.uniform(-1.0, 1.0, (n, 6)).astype(np.float32)
        vobs, vr, vte, _, _ = venv.step(a)
        for i, e in enumerate(singles):
            o, r, te, _, _ = e.step(a[i])
            assert r == vr[i] and te == vte[i]
            if te:
                ended += 1
                o, _ = e.reset()
            np.testing.assert_array_equal(vobs[i], o)
    assert ended >= 1  # a termination code crossed from a thread too


def test_single_and_vector_infos_have_one_key_list_and_equal_values():

    from fault_aircraft_env.task import INFO_KEYS

    n = 3
    opts = [
        {"failure": {"type": "engine_out", "engine": 1, "onset_s": 0.1}},
        {  # unrecoverable: no steady flight anywhere in the envelope
            "failure": [
                {"type": "rudder_jam", "angle_deg": 8.0, "onset_s": 0.1},
                {"type": "engine_out", "engine": 1, "onset_s": 0.1},
            ]
        },
        {"failure": [{"type": "elevator_jam", "angle_deg": 0.0, "onset_s": 0.2}, {"type": "aileron_jam"}]},
    ]
    venv = FaultAircraftVectorEnv(n)
    singles = [FaultAircraftEnv() for _ in range(n)]
    _, vinfo = venv.reset(seed=5, options={"envs": opts})
    sinfos = [e.reset(seed=5 + i, options=opts[i])[1] for i, e in enumerate(singles)]
    for _ in range(6):
        a = np.full((n, 6), 0.9, np.float32)  # hard over: a termination comes soon
        _, _, _, _, vinfo = venv.step(a)
        sinfos = [e.step(a[i])[4] for i, e in enumerate(singles)]
        for i, si in enumerate(sinfos):
            assert set(si) - {"recoverable_reason", "termination"} == set(INFO_KEYS)
            for k, v in si.items():
                assert vinfo[f"_{k}"][i], k
                w = vinfo[k]
                if isinstance(v, dict):
                    assert all(np.array_equal(v[j], w[j][i]) for j in v), k
                else:
                    assert np.array_equal(np.asarray(v), np.asarray(w[i])), k
            for k in ("recoverable_reason", "termination"):
                assert (k in si) == bool(vinfo.get(f"_{k}", np.zeros(n, bool))[i])
    assert "recoverable_reason" in sinfos[1]
    # every failure spec has the same keys, so batched clients can stack them, and reads back
    specs = [f for info in sinfos for f in info["failure"]]
    assert len(specs) == 5 and all(tuple(f) == SPEC_KEYS for f in specs)
    again = FaultAircraftEnv()
    assert again.reset(seed=0, options={"failure": sinfos[2]["failure"]})[1]["failure"] == sinfos[2]["failure"]


# --- defects found from outside (issue 32): each refused where it enters, naming the value --------
def test_gym_make_runs_the_episode_the_user_asked_for_and_says_so():
    env = gym.make("FaultAircraft-v0", episode_s=90.0)
    assert env.spec.max_episode_steps == 1800
    env.reset(seed=0, options={"failure": {"type": "none"}})
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.zeros(6, np.float32))
        assert not terminated
        steps += 1
    assert steps == 1800
    assert gym.make("FaultAircraft-v0").spec.max_episode_steps == 1200
    venv = gym.make_vec("FaultAircraft-v0", num_envs=2, episode_s=90.0)
    assert venv.spec.max_episode_steps == venv.max_episode_steps == 1800


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"episode_s": 1e9}, r"episode_s = 1000000000.0 must be a number of seconds in \(0, 3600\]"),
        ({"episode_s": 1e300}, r"episode_s = 1e\+300 must be a number of seconds"),
        ({"episode_s": 0.001}, r"episode_s = 0.001 at control_hz = 20.0 gives 0.02 decision steps"),
        ({"failure_probabilities": "abc"}, r"failure_probabilities = 'abc' must be None or a list of numbers"),
        ({"aircraft": "."}, r"aircraft file '.' is a folder"),
    ],
)
def test_bad_settings_are_refused_at_make_naming_the_value(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FaultAircraftEnv(**kwargs)


def test_an_unknown_setting_is_a_type_error_as_python_raises_for_a_keyword():
    from fault_aircraft_env.checks import UnknownSettingError

    with pytest.raises(TypeError, match="frameskip"):
        FaultAircraftEnv(frameskip=1)
    with pytest.raises(UnknownSettingError):  # and still the ValueError the project raises elsewhere
        fault_aircraft_env.make(frameskip=1)
    assert issubclass(UnknownSettingError, ValueError)


@pytest.mark.parametrize("steps", ["5", float("inf"), "abc", [5], True, 0])
def test_make_vec_refuses_a_time_limit_that_is_not_a_count(steps):
    with pytest.raises(ValueError, match=rf"max_episode_steps = {re.escape(repr(steps))}: allowed is an integer"):
        fault_aircraft_env.make_vec(2, max_episode_steps=steps)


@pytest.mark.parametrize(
    "options, message",
    [
        ("x", r"reset options = 'x' must be a dict"),
        ([1], r"reset options = \[1\] must be a dict"),
        ({"initial": []}, r"options\['initial'\] must be a dict .* got \[\]"),
    ],
)
def test_reset_refuses_options_of_the_wrong_kind(options, message):
    env = FaultAircraftEnv()
    env.reset(seed=0)
    before = env.task.X.copy()
    with pytest.raises(ValueError, match=message):
        env.reset(seed=1, options=options)
    np.testing.assert_array_equal(env.task.X, before)


@pytest.mark.parametrize("seed", ["abc", 1.5, -1, [0]])
def test_vector_reset_refuses_a_seed_that_is_not_an_integer(seed):
    venv = FaultAircraftVectorEnv(2)
    with pytest.raises(ValueError, match=r"seed = "):
        venv.reset(seed=seed)


def test_flat_info_is_numeric_stackable_and_equals_the_full_info():
    venv = FaultAircraftVectorEnv(3, info_mode="flat", turbulence="light")
    full = FaultAircraftVectorEnv(3, turbulence="light")
    venv.reset(seed=4)
    full.reset(seed=4)
    a = np.zeros((3, 6), np.float32)
    for _ in range(5):
        _, _, _, _, flat = venv.step(a)
        _, _, _, _, info = full.step(a)
    for key, value in flat.items():
        assert isinstance(value, np.ndarray) and value.dtype != object and value.shape[0] == 3, key
    np.testing.assert_array_equal(flat["state"], info["state"])
    np.testing.assert_array_equal(flat["reference_altitude_m"], info["reference"]["altitude_m"])
    np.testing.assert_array_equal(flat["reward_altitude"], info["reward_terms"]["altitude"])
    single = FaultAircraftEnv(info_mode="flat", turbulence="light")
    single.reset(seed=4)
    for _ in range(5):
        *_, one = single.step(a[0])
    assert set(one) == {k for k in flat if not k.startswith("_")}
    np.testing.assert_array_equal(one["state"], flat["state"][0])
    with pytest.raises(ValueError, match="info_mode = 'tree': allowed 'full', 'flat'"):
        FaultAircraftEnv(info_mode="tree")


def test_torchrl_flies_the_env_single_and_batched():
    """torchrl's GymEnv passes frameskip=1 and retries only on Python's own TypeError wording;
    batched, it stacks every info key, which the flat info allows (SAME_STEP and DISABLED, the
    modes torchrl takes)."""
    from torchrl.envs import GymEnv, GymWrapper  # in the test extra: a missing torchrl fails here

    single = GymEnv("FaultAircraft-v0")
    assert single.rollout(5)["next", "reward"].shape == (5, 1)
    for mode in ("SameStep", "Disabled"):
        batched = GymWrapper(fault_aircraft_env.make_vec(3, autoreset_mode=mode, info_mode="flat"))
        td = batched.rollout(5)
        assert td["next", "reward"].shape == (3, 5, 1)
        assert td["next", "observation"].shape == (3, 5, 28)


@pytest.mark.parametrize("task", ["hard", "damage"])
def test_task_ids_are_the_env_with_the_tasks_conditions(task):
    import json

    from fault_aircraft_env.env import FaultAircraftEnv
    from fault_aircraft_env.registration import TASK_IDS
    from fault_aircraft_env.suites import TASKS

    made = gym.make(TASK_IDS[task])
    direct = FaultAircraftEnv(**json.loads(json.dumps(TASKS[task])))
    assert made.spec.max_episode_steps == direct.config.episode_steps == 1800
    a, _ = made.reset(seed=7)
    b, _ = direct.reset(seed=7)
    for _ in range(40):
        np.testing.assert_array_equal(a, b)
        act = np.full(6, 0.05, dtype=np.float32)
        a = made.step(act)[0]
        b = direct.step(act)[0]
    # keywords go on top of the task's, as for train.py --task
    assert gym.make(TASK_IDS[task], episode_s=30.0).spec.max_episode_steps == 600
    vec = gym.make_vec(TASK_IDS[task], num_envs=2)
    assert vec.task.config == direct.config


def _episode_end(venv, action):
    """Step until sub-env 0's episode ends (SAME_STEP: it is reset in that step)."""
    for _ in range(10_000):
        *_, terminated, truncated, _ = venv.step(action)
        if terminated[0] or truncated[0]:
            return
    raise AssertionError("sub-env 0 never finished")


def test_a_queued_scenario_poses_an_episode_again_and_leaves_the_draws_as_they_were():
    """``scenario(i)`` queued for another sub-env's autoreset flies i's episode (calm air,
    nominal aircraft; to rounding: the heading passes through degrees); it is used once, and
    the draws after it are the ones an env without the queue makes (the reset draws its
    numbers either way)."""
    kw = {"episode_s": 2.0, "autoreset_mode": "SameStep"}
    queued, plain = FaultAircraftVectorEnv(2, **kw), FaultAircraftVectorEnv(2, **kw)
    queued.reset(seed=[1, 2])
    plain.reset(seed=[1, 2])
    start_1, scenario_1 = queued.task.X[1].copy(), queued.scenario(1)
    queued.queue_options(0, scenario_1)
    hold = np.zeros((2, 6), np.float32)
    for env in (queued, plain):
        _episode_end(env, hold)
    np.testing.assert_allclose(queued.task.X[0], start_1, rtol=1e-14, atol=0)
    assert queued.task.failure_specs[0] == scenario_1["failure"] != plain.task.failure_specs[0]
    for env in (queued, plain):
        _episode_end(env, hold)
    np.testing.assert_array_equal(queued.task.X[0], plain.task.X[0])
    assert queued.task.failure_specs[0] == plain.task.failure_specs[0]


@pytest.mark.parametrize(
    ("index", "options", "message"),
    [
        (2, None, "sub-env index = 2: allowed is an integer in [0, 1]"),
        (True, None, "sub-env index = True: allowed is an integer in [0, 1], got bool"),
        (0, {"failure": {"type": "rudder_jam", "angle_deg": "x"}}, "options['failure']: angle_deg = 'x'"),
        (0, {"initial": {"mach": 0.9}}, "options['initial']['mach'] = 0.9 must be a number in [0.2, 0.8]"),
        (0, {"start": {}}, "unknown reset option(s) ['start']"),
        # what only the aircraft can tell: refused here as the reset would refuse it, not in a step
        (0, {"failure": [{"type": "icing", "eta": 0.1}] * 2}, "options['failure']: two failures of the same icing"),
        (0, {"failure": {"type": "rudder_jam", "angle_deg": 89}}, "rudder jam angle 89 deg is outside the rudder's"),
    ],
)
def test_bad_queued_options_are_refused_when_given_and_the_queue_kept(index, options, message):
    venv = FaultAircraftVectorEnv(2)
    venv.reset(seed=[1, 2])
    kept = {"failure": {"type": "elevator_jam", "angle_deg": 4.0, "onset_s": 1.0}}
    venv.queue_options(0, kept)
    with pytest.raises(ValueError, match=re.escape(message)):
        venv.queue_options(index, options)
    venv.reset(options={"reset_mask": np.array([True, False])})  # a reset without options of its own
    assert venv.task.failure_specs[0][0]["angle_deg"] == 4.0


def test_a_perturbed_aircraft_keeps_its_fins_nominal_arm_and_the_attacks_case_resets():
    """The fin's lever arm is geometry: model uncertainty scatters Cndr and CYdr apart, and their
    ratio once stretched the arm up to four times, so that a lost fin took more pitch inertia
    than the aircraft had (Iyy = -3.7e5 kg m^2 for this reset)."""
    from fault_aircraft_env.params import default_params

    p = default_params()
    q = p.perturbed(0.3, np.random.default_rng(0))
    assert (q.fin_lv_b, q.fin_zv_b) == (p.fin_lv_b, p.fin_zv_b) == (-p.Cndr / p.CYdr, p.Cldr / p.CYdr)
    assert -q.Cndr / q.CYdr != pytest.approx(p.fin_lv_b, rel=0.1)  # the ratio the arm no longer follows
    env = gym.make("FaultAircraft-v0", model_uncertainty=0.3)
    _, info = env.reset(seed=134, options={"failure": {"type": "vertical_tail_loss", "fraction": 1.0}})
    assert info["failure"][0]["type"] == "vertical_tail_loss"


def _with_iyy(tmp_path, name, iyy):
    """The data file's aircraft with another pitch inertia, as a data file of its own."""
    data = Path(fault_aircraft_env.__file__).parent / "data" / "thesis_transport.toml"
    out = tmp_path / f"{name}.toml"
    out.write_text(re.sub(r"^Iyy = \{ value = [0-9.e+]+", f"Iyy = {{ value = {iyy!r}", data.read_text(), flags=re.M))
    return out


def test_an_unphysical_damaged_draw_is_drawn_again_and_a_batch_never_wedges(tmp_path):
    """An aircraft whose pitch inertia is barely more than its fin takes: at model uncertainty
    0.3 a lost fin leaves many drawn aircraft with Iyy <= 0. Those are drawn again from the
    generator's next state, so thousands of autoresets never raise; where even the nominal
    aircraft is left unphysical, the reset is refused in one line naming the failure."""
    from fault_aircraft_env.damage import damaged_params
    from fault_aircraft_env.params import ParamsError, default_params, load_params

    p = default_params()
    fin = {"type": "vertical_tail_loss", "fraction": 1.0}
    taken = p.Iyy - damaged_params(p, fin).Iyy  # what the fin takes from Iyy
    frail = _with_iyy(tmp_path, "frail", 1.2 * taken)
    rng = np.random.default_rng(0)
    unphysical = 0
    for _ in range(200):
        try:
            damaged_params(load_params(frail).perturbed(0.3, rng), fin)
        except ParamsError:
            unphysical += 1
    assert unphysical > 20  # the case the redraw is for is common for this aircraft
    envs = fault_aircraft_env.make_vec(
        8, aircraft=str(frail), model_uncertainty=0.3, failure_types=["vertical_tail_loss"], episode_s=1.0
    )
    envs.reset(seed=0)
    ends = 0
    while ends < 2000:
        _, _, term, trunc, _ = envs.step(np.zeros((8, 6), dtype=np.float32))
        ends += int(np.sum(term | trunc))
    envs.close()
    broken = _with_iyy(tmp_path, "broken", 0.9 * taken)
    with pytest.raises(ValueError, match=r"failure \[\{'type': 'vertical_tail_loss'.*no physical aircraft: .*Iyy"):
        gym.make("FaultAircraft-v0", aircraft=str(broken)).reset(seed=0, options={"failure": fin})


_BIG = 10**400  # an integer beyond a float's range: once an OverflowError deep in a check


def _nested(depth):
    spec: list = []
    for _ in range(depth):
        spec = [spec]
    return spec


@pytest.mark.parametrize(
    ("make", "options", "message"),
    [
        (
            {},
            {"failure": {"type": "elevator_jam", "angle_deg": 1, "onset_s": _BIG}},
            r"onset_s = 1000.*\(401 characters\)",
        ),
        ({}, {"failure": {"type": "elevator_jam", "angle_deg": _BIG}}, r"angle_deg = 1000.*characters\): allowed is"),
        (
            {},
            {"failure": {"type": "icing", "eta": 0.1, "growth_s": _BIG}},
            r"growth_s = 1000.*characters\): allowed is",
        ),
        ({}, {"failure": {"type": "cg_shift", "dx_m": _BIG}}, r"dx_m = 1000.*characters\): allowed is"),
        ({}, {"initial": {"heading_deg": _BIG}}, r"\['heading_deg'\] = 1000.*characters\) must be a number"),
        ({}, {"failure": _nested(50_000)}, r"nested more than 8 lists deep"),
        ({"turbulence": {"severe": 1}}, None, r"turbulence = \{'severe': 1\}: allowed None, 'light'"),
        ({"turbulence": [["severe"]]}, None, r"turbulence = \[\['severe'\]\]: allowed"),
        ({"sensor_noise": 1e308}, None, r"sensor_noise = 1e\+308: allowed is a standard deviation in \[0, 10\]"),
        ({"sensor_bias": 1e308}, None, r"sensor_bias = 1e\+308: allowed is"),
        (
            {"wind_ned_m_s": (1e6, 0, 0)},
            None,
            r"wind_ned_m_s = \(1000000.0, 0, 0\) must be three numbers in \[-100, 100\]",
        ),
        ({"engine_ramp_s": _BIG}, None, r"engine_ramp_s = 1000.*characters\)"),
        # keys of two types, which sorted() cannot order: the message still names them
        ({}, {"failure": {"type": "elevator_jam", "angle_deg": 1, "x": 1, 3: 1}}, r"unknown key\(s\) \[3, 'x'\]"),
        ({}, {"initial": {"mach": 0.5, 7: 1, "y": 2}}, r"unknown key\(s\) \[7, 'y'\] in options"),
    ],
)
def test_the_third_attacks_inputs_give_one_line_naming_the_setting(make, options, message):
    with pytest.raises(ValueError, match=message) as info:
        gym.make("FaultAircraft-v0", **make).reset(seed=0, options=options)
    assert "\n" not in str(info.value) and len(str(info.value)) < 300


def test_seeds_and_initial_values_are_taken_alike_by_single_and_batched_envs():
    """numpy's integers are integers and a bool is not, for the single env as for the batch."""
    env = gym.make("FaultAircraft-v0")
    obs, _ = env.reset(seed=np.int64(3))
    np.testing.assert_array_equal(obs, env.reset(seed=3)[0])
    with pytest.raises(ValueError, match="seed = True: allowed is an integer >= 0, got bool"):
        env.reset(seed=True)
    venv = fault_aircraft_env.make_vec(2)
    venv.reset(seed=np.int64(3))
    with pytest.raises(ValueError, match="seed = True"):
        venv.reset(seed=True)
    a = env.reset(seed=0, options={"initial": {"altitude_m": np.int64(4000)}})[0]
    np.testing.assert_array_equal(a, env.reset(seed=0, options={"initial": {"altitude_m": 4000.0}})[0])


def test_damage_at_an_undefined_time_is_refused():
    from fault_aircraft_env.damage import damaged_params
    from fault_aircraft_env.params import default_params

    with pytest.raises(ValueError, match=r"t = nan: allowed is a time in seconds"):
        damaged_params(default_params(), {"type": "vertical_tail_loss", "fraction": 1.0}, t=math.nan)


def test_a_tail_first_flight_ends_out_of_the_model_not_as_a_blow_up():
    """Without envelope limits an elevator jammed -10 deg pitches the aircraft up until it
    flies tail first (alpha past 90 deg at about 18 m/s). The equations of motion in body
    axes are regular there, so it is no blow-up: the episode ends "out_of_model", where the
    linear aerodynamics of attached flow stop meaning anything."""
    env = gym.make("FaultAircraft-v0", envelope_limits=False, episode_s=120.0)
    env.reset(seed=0, options={"failure": {"type": "elevator_jam", "angle_deg": -10.0, "onset_s": 0.0}})
    task = env.unwrapped.task
    for _ in range(1200):
        obs, _, term, trunc, info = env.step(np.zeros(6, dtype=np.float32))
        if term or trunc:
            break
        assert np.all(np.isfinite(task.X[0])) and np.all(np.isfinite(task.Y[0]))
    assert term and info["termination"] == "out_of_model" and np.all(np.isfinite(obs))


def test_a_copied_aircraft_flies_bit_for_bit_as_its_original():
    from fault_aircraft_env.suites import TASKS
    from fault_aircraft_env.task import FaultTask, TaskConfig

    # the damage task: turbulence, sensor noise and bias, a perturbed aircraft, damage with
    # a second failure, onsets after the copy; the copy is taken mid-flight
    venv = FaultAircraftVectorEnv(3, **TASKS["damage"])
    fail = [
        {"type": "wing_tip_loss", "side": "left", "span_fraction": 0.2, "onset_s": 6.0},
        {"type": "engine_out", "engine": 2, "onset_s": 6.0},
    ]
    venv.reset(seed=11, options={"envs": [{}, {"failure": fail}, {}]})
    rng = np.random.default_rng(0)
    for _ in range(40):
        venv.step(rng.uniform(-0.3, 0.3, (3, 6)))
    plan = FaultTask(venv.config, 4)
    plan.copy_from(venv.task, 1)
    assert plan.failure_specs[3] == venv.task.failure_specs[1] and plan.aircraft[2] is venv.task.aircraft[1]
    original = venv.task
    for _ in range(200):
        a = rng.uniform(-0.5, 0.5, 6)
        original.step(np.stack([np.zeros(6), a, np.zeros(6)]))
        plan.step(np.tile(a, (4, 1)))
        for name in ("X", "ACT", "OBS", "R", "CODE", "GUST", "TERMS", "Y"):
            for k in range(4):
                assert np.array_equal(getattr(plan, name)[k], getattr(original, name)[1]), name
    assert original.T[1] > 6.0 + 5.0 and original.TURB_LEVEL[1] == plan.TURB_LEVEL[0]
    with pytest.raises(ValueError, match="same config"):
        FaultTask(TaskConfig(), 2).copy_from(original, 0)
    with pytest.raises(ValueError, match=r"aircraft 3: allowed is an integer in \[0, 3\)"):
        plan.copy_from(original, 3)
