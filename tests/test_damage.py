"""Damage and model uncertainty: identities at zero damage, the closed forms of each model,
the signs of their effects, trims of the damaged aircraft, and the env's handling of them."""

import math

import gymnasium as gym
import numpy as np
import pytest

import fault_aircraft_env
from fault_aircraft_env.damage import (
    FIN_MASS_FRACTION,
    ICING_FACTORS,
    ICING_STALL_FACTOR,
    damaged_params,
    fin_shares,
    tip_loss,
)
from fault_aircraft_env.dynamics import derivatives
from fault_aircraft_env.env import FaultAircraftEnv
from fault_aircraft_env.failures import DAMAGE_TYPES, FailureError, FailureSampler, parse_failures
from fault_aircraft_env.params import UNCERTAIN, ParamIndex
from fault_aircraft_env.state import X, Y
from fault_aircraft_env.suites import TASKS, load_suite
from fault_aircraft_env.trim import recoverable_after, trim_for_failures

G0 = 9.80665
OFF_GRID = 0.37  # an onset between decision steps, where a real change would split the RK4 step
TRIVIAL = [
    {"type": "effectiveness_loss", "surface": "elevator", "effectiveness": 1.0, "onset_s": OFF_GRID},
    {"type": "icing", "eta": 0.0, "onset_s": OFF_GRID, "growth_s": 5.0},
    {"type": "cg_shift", "dx_m": 0.0, "dy_m": 0.0, "onset_s": OFF_GRID},
    {"type": "vertical_tail_loss", "fraction": 0.0, "onset_s": OFF_GRID},
    {"type": "wing_tip_loss", "side": "left", "span_fraction": 0.0, "onset_s": OFF_GRID},
]
FULL = [
    {"type": "effectiveness_loss", "surface": "aileron", "effectiveness": 0.4, "onset_s": 2.0},
    {"type": "icing", "eta": 0.15, "onset_s": 1.0, "growth_s": 10.0},
    {"type": "cg_shift", "dx_m": -1.0, "dy_m": 0.3, "onset_s": 1.0, "growth_s": 5.0},
    {"type": "vertical_tail_loss", "fraction": 0.6, "onset_s": 2.0},
    {"type": "wing_tip_loss", "side": "right", "span_fraction": 0.2, "onset_s": 2.0},
]


def _fly(env, seed, options, steps=300):
    obs, _ = env.reset(seed=seed, options=options)
    out = [obs]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-0.1, 0.1, 6).astype(np.float32))
        out.append(np.append(obs, r))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("spec", TRIVIAL, ids=[s["type"] for s in TRIVIAL])
def test_zero_damage_is_the_intact_aircraft_bit_for_bit(spec):
    kw = {"turbulence": "moderate", "sensor_noise": 0.01}
    intact = _fly(FaultAircraftEnv(**kw), 5, {"failure": {"type": "engine_out", "engine": 1, "onset_s": 1.0}})
    damaged = _fly(FaultAircraftEnv(**kw), 5, {"failure": [spec, {"type": "engine_out", "engine": 1, "onset_s": 1.0}]})
    assert len(intact) == len(damaged)
    for a, b in zip(intact, damaged, strict=True):
        np.testing.assert_array_equal(a, b)


def test_damage_at_full_effect_changes_the_flight():
    for spec in FULL:
        intact = _fly(FaultAircraftEnv(), 3, {"failure": {"type": "none"}}, 200)
        damaged = _fly(FaultAircraftEnv(), 3, {"failure": spec}, 200)
        assert not np.array_equal(intact[-1], damaged[-1]), spec["type"]


def test_cg_shift_is_the_moment_transfer_of_the_force(params, normal_trim):
    """M_cg = M_ref - d x F for F the aerodynamic and thrust force (gravity acts at the c.g.)."""
    x, u = normal_trim.x.copy(), normal_trim.u
    x[X.v], x[X.p], x[X.r] = 3.0, 0.02, -0.01  # a state with side force and every moment
    dx, dy = -0.8, 0.4
    xd0, y0 = derivatives(x, u, params, with_outputs=True)
    d = damaged_params(params, {"type": "cg_shift", "dx_m": dx, "dy_m": dy})
    xd1 = derivatives(x, u, d)
    W = params.m * G0
    Fx, Fy, Fz = y0[Y.nx] * W, y0[Y.ny] * W, -y0[Y.nz] * W
    dL, dM, dN = -dy * Fz, dx * Fz, dy * Fx - dx * Fy
    assert params.Ixz == 0.0  # so each axis' acceleration carries its own moment only
    assert (xd1[X.p] - xd0[X.p]) * params.Ixx == pytest.approx(dL, rel=1e-9)
    assert (xd1[X.q] - xd0[X.q]) * params.Iyy == pytest.approx(dM, rel=1e-9)
    assert (xd1[X.r] - xd0[X.r]) * params.Izz == pytest.approx(dN, rel=1e-9)
    np.testing.assert_array_equal(xd1[:3], xd0[:3])  # the forces do not move


def _pitch_stiffness(params, tr):
    """d(qdot)/d(alpha) at the trim, s^-2 (negative: statically stable)."""
    x = tr.x.copy()
    V, a = math.hypot(x[X.u], x[X.w]), math.atan2(x[X.w], x[X.u])

    def qdot(al):
        xx = x.copy()
        xx[X.u], xx[X.w] = V * math.cos(al), V * math.sin(al)
        return derivatives(xx, tr.u, params)[X.q]

    return (qdot(a + 1e-4) - qdot(a - 1e-4)) / 2e-4


def test_aft_cg_leaves_less_static_margin_and_a_trim_with_more_up_elevator(params, normal_trim):
    k0 = _pitch_stiffness(params, normal_trim)
    aft = damaged_params(params, {"type": "cg_shift", "dx_m": -1.0})
    fwd = damaged_params(params, {"type": "cg_shift", "dx_m": 1.0})
    assert k0 < 0 and _pitch_stiffness(aft, normal_trim) > 0.5 * k0 and _pitch_stiffness(fwd, normal_trim) < 1.5 * k0
    tr_aft = trim_for_failures(aft, normal_trim.condition, [], normal_trim.u)
    tr_fwd = trim_for_failures(fwd, normal_trim.condition, [], normal_trim.u)
    # de > 0 is nose down: an aft c.g. (nose-up moment) is trimmed with more of it, a forward one with less
    assert tr_aft.values["de"] > normal_trim.values["de"] > tr_fwd.values["de"]
    np.testing.assert_allclose(derivatives(tr_aft.x, tr_aft.u, aft)[:9], 0.0, atol=1e-7)


def test_lateral_cg_shift_rolls_toward_it_and_is_trimmed_with_opposite_aileron(params, normal_trim):
    d = damaged_params(params, {"type": "cg_shift", "dx_m": 0.0, "dy_m": 0.5})
    assert derivatives(normal_trim.x, normal_trim.u, d)[X.p] > 0  # c.g. right: right wing down
    tr = trim_for_failures(d, normal_trim.condition, [], normal_trim.u)
    assert tr.values["da"] < 0  # da > 0 rolls right wing down; the trim needs the other way


def test_a_quarter_span_tip_loss_loses_lift_and_rolls_as_an_independent_lifting_line_gives(params):
    """An independent lifting line over the same elliptic-chord wing (S, b of the data file),
    25 % of one semi-span removed, loses 13.6 % of the lift and rolls with -0.051 CL (issue
    60); the package's vortex-lattice table agrees within 5 %. The strip model it replaced
    gave 7.2 % and -0.033 CL."""
    lift, roll, damping, aileron, mass, x_c, eta_c = tip_loss(0.25, params)
    assert lift == pytest.approx(0.136, rel=0.05)
    assert roll == pytest.approx(-0.051, rel=0.05)
    assert 0.21 < damping < 0.4  # more than the strip model's 21 %: the new tip unloads
    # the left aileron (0.65-0.95 of the semi-span) loses two thirds of its span: a third of the
    # roll power by strips, more with the tip's unloading
    assert 1.0 / 3.0 < aileron < 0.5
    assert mass == pytest.approx(0.014, rel=0.01)  # NASA's GTM T2 25 % tip: -1.4 % of the mass
    assert x_c < 0.0 and 0.8 < eta_c < 0.9  # behind the unswept quarter-chord line, outboard
    assert tip_loss(0.0, params)[:5] == (0.0, 0.0, 0.0, 0.0, 0.0)


def test_the_tip_loss_table_is_what_the_vortex_lattice_script_computes():
    pytest.importorskip("aerosandbox")  # an offline tool: the package reads the stored table
    from script_loader import load_script

    assert load_script("scripts/wing_tip_table.py").main(["--check"]) == 0


def test_a_lost_wing_tip_makes_the_inertia_asymmetric_and_the_equations_use_the_whole_tensor(params, normal_trim):
    """A tip lost off one side leaves a product of inertia Ixy (GTM's 25 % wing-off case has ten
    times its intact one); the angular accelerations are I^-1 (M - omega x I omega) with the
    whole tensor, checked against a direct solve."""
    left = damaged_params(params, {"type": "wing_tip_loss", "side": "left", "span_fraction": 0.25})
    right = damaged_params(params, {"type": "wing_tip_loss", "side": "right", "span_fraction": 0.25})
    assert left.Ixy != 0.0 and left.Ixy == pytest.approx(-right.Ixy) and params.Ixy == params.Iyz == 0.0
    x = normal_trim.x.copy()
    x[X.p], x[X.q], x[X.r] = 0.2, -0.1, 0.15
    xd = derivatives(x, normal_trim.u, left)
    inertia = np.array(
        [[left.Ixx, -left.Ixy, -left.Ixz], [-left.Ixy, left.Iyy, -left.Iyz], [-left.Ixz, -left.Iyz, left.Izz]]
    )
    # the same aircraft with Ixy = 0 takes the symmetric path; the moments acting are the same,
    # so I omega_dot + omega x I omega, each with its own tensor, must agree
    w = x[[X.p, X.q, X.r]]
    symmetric = left.replace(Ixy=0.0)
    inertia_s = inertia.copy()
    inertia_s[0, 1] = inertia_s[1, 0] = 0.0
    xs = derivatives(x, normal_trim.u, symmetric)
    moment = inertia @ xd[[X.p, X.q, X.r]] + np.cross(w, inertia @ w)
    moment_s = inertia_s @ xs[[X.p, X.q, X.r]] + np.cross(w, inertia_s @ w)
    np.testing.assert_allclose(moment, moment_s, rtol=1e-9)
    assert not np.allclose(xd[[X.p, X.q, X.r]], xs[[X.p, X.q, X.r]], rtol=1e-6)  # and Ixy does change them


@pytest.mark.parametrize("side, sign", [("left", -1.0), ("right", 1.0)])
def test_wing_tip_loss_rolls_toward_the_damaged_side(params, normal_trim, side, sign):
    """The intact wing keeps its lift, so the aircraft rolls toward the damaged one: a left
    tip lost is a left-wing-down (negative) moment, trimmed with right-wing-down aileron
    (da > 0). (Issue 28 states the opposite sign; the physics and the trim agree on this one.)"""
    spec = {"type": "wing_tip_loss", "side": side, "span_fraction": 0.2}
    d = damaged_params(params, spec)
    xd, y = derivatives(normal_trim.x, normal_trim.u, d, with_outputs=True)
    assert sign * xd[X.p] > 0.1  # rad/s^2
    assert y[Y.nz] < 1.0  # less lift at the same attitude
    lift, _, _, _, mass, _, _ = tip_loss(0.2, params)
    assert d.CLa == pytest.approx(params.CLa * (1 - lift))
    assert d.m == pytest.approx(params.m * (1 - mass)) and d.Ixx < params.Ixx and d.Iyy < params.Iyy
    assert sign * d.dy_cg < 0  # the c.g. moves away from the lost mass
    assert d.Clp > params.Clp  # less roll damping (Clp < 0)
    tr = trim_for_failures(d, normal_trim.condition, [], normal_trim.u)
    assert -sign * tr.values["da"] > math.radians(5.0)
    np.testing.assert_allclose(derivatives(tr.x, tr.u, d)[:9], 0.0, atol=1e-7)


def test_fin_shares_come_from_the_rudder_and_the_whole_fin_takes_the_directional_stability(params):
    cyb, cnb, _, cyr, cnr, clr, cyp, cnp, lv, zv = fin_shares(params.packed())
    assert lv == pytest.approx(-params.Cndr / params.CYdr) and lv > 0 and zv > 0  # aft and above the c.g.
    assert cyr == pytest.approx(params.CYr)  # the fin gives all of CYr
    assert cyb < 0 and cnb > params.Cnb  # the fin is more than all of the weathercock stability
    assert abs(cnr) <= abs(params.Cnr) and abs(clr) <= abs(params.Clr) and abs(cyp) <= abs(params.CYp)
    assert cyp < 0 and cnp > 0  # a roll rate sideslips the fin above the c.g.: side force, and yaw from it
    full = damaged_params(params, {"type": "vertical_tail_loss", "fraction": 1.0})
    half = damaged_params(params, {"type": "vertical_tail_loss", "fraction": 0.5})
    assert full.Cnb < half.Cnb < params.Cnb and full.Cnb < 0  # without the fin: directionally unstable
    neutral = params.Cnb / cnb  # the share of the fin whose loss leaves no weathercock stability
    assert damaged_params(params, {"type": "vertical_tail_loss", "fraction": neutral}).Cnb == pytest.approx(
        0, abs=1e-12
    )
    assert full.CYdr == full.Cldr == full.Cndr == 0.0
    assert half.Cndr == pytest.approx(0.5 * params.Cndr)
    assert full.m == pytest.approx(params.m * (1 - FIN_MASS_FRACTION)) and full.dx_cg > 0  # the c.g. moves forward
    assert (full.CYp, full.Cnp) == pytest.approx((params.CYp - cyp, params.Cnp - cnp))
    # NASA's GTM T2 vertical-tail loss: -2.3 % of the mass and -9.7 % of Izz; this aircraft's
    # longer fin arm gives a little more of the yaw inertia
    assert FIN_MASS_FRACTION == 0.023 and full.Izz / params.Izz - 1 == pytest.approx(-0.097, abs=0.015)


def test_whole_fin_lost_is_trimmed_with_the_rudder_as_a_frozen_surface(params, normal_trim):
    spec = {"type": "vertical_tail_loss", "fraction": 1.0}
    assert recoverable_after(params, normal_trim.condition, spec, normal_trim) == (True, "")


# the published Twin Otter k' (FGDATA/fgdata Aircraft-uiuc/TwinOtter{All,Wing,Tail}Ice/aircraft.dat),
# typed here from the files, by this model's derivative: CZ ~ -CL, CX0 = -CD0
TWIN_OTTER = {
    "all": {
        "CD0": 6.52696,
        "CLa": -1.48148,
        "CLq": -0.20741,
        "CLde": -1.40741,
        "Cma": -1.46667,
        "Cmq": -0.51852,
        "Cmde": -1.48148,
    },
    "wing": {
        "CD0": 2.64444,
        "CLa": -0.83259,
        "CLq": -0.20741,
        "CLde": -0.33970,
        "Cma": -0.28346,
        "Cmq": -0.51852,
        "Cmde": -0.26504,
    },
    "tail": {
        "CD0": 1.58844,
        "CLa": -0.36593,
        "CLq": -0.20741,
        "CLde": -1.05556,
        "Cma": -0.53244,
        "Cmq": -0.51852,
        "Cmde": -1.24756,
    },
}
TWIN_OTTER_LATERAL = {
    "CYb": -2.96296,
    "Cnb": -2.96296,
    "Clb": -1.48148,
    "Clp": -1.48148,
    "Clda": -1.48148,
    "Cnr": -0.88889,
    "CYdr": -1.18519,
    "Cldr": -1.18519,
    "Cndr": -1.18519,
}


@pytest.mark.parametrize("location", ["all", "wing", "tail"])
def test_icing_changes_each_derivative_by_the_published_twin_otter_factor(params, location):
    """At eta = 0.2 each derivative of the Twin Otter set changes by its published k' (within
    5 %), and the severity ramps in over growth_s."""
    spec = {"type": "icing", "eta": 0.2, "onset_s": 10.0, "growth_s": 20.0, "location": location}
    full = damaged_params(params, spec)
    for name, k in (TWIN_OTTER[location] | TWIN_OTTER_LATERAL).items():
        measured = (getattr(full, name) / getattr(params, name) - 1.0) / 0.2
        assert measured == pytest.approx(k, rel=0.05), (location, name)
    assert full.CL0 == params.CL0 and full.Cm0 == params.Cm0  # kCZo = kCmo = 0
    assert set(ICING_FACTORS[location]) >= set(TWIN_OTTER[location]) | set(TWIN_OTTER_LATERAL)
    stall = params.alpha_stall * (1 + 0.2 * ICING_STALL_FACTOR) if location != "tail" else params.alpha_stall
    assert full.alpha_stall == pytest.approx(stall)
    half = damaged_params(params, spec, t=20.0)
    assert half.CD0 == pytest.approx(params.CD0 * (1 + 0.1 * TWIN_OTTER[location]["CD0"]), rel=1e-9)
    assert damaged_params(params, spec, t=9.99).packed().tolist() == params.packed().tolist()


def test_the_lateral_directional_axes_are_hurt_more_than_pitch_as_measured():
    """The docs once assumed ice hurts the lateral axes half as much as pitch; the flight data
    say the reverse: at eta = 0.2 the set takes 59 % of Cnb (the old factors took 5 %)."""
    from fault_aircraft_env.params import default_params

    p = default_params()
    iced = damaged_params(p, {"type": "icing", "eta": 0.2})
    assert 1.0 - iced.Cnb / p.Cnb == pytest.approx(0.59, abs=0.01)
    assert 1.0 - iced.Cnb / p.Cnb > 1.0 - iced.Cma / p.Cma


def test_iced_aircraft_stalls_at_its_lower_stall_angle():
    env = FaultAircraftEnv(action_mode="trim_offset")
    env.reset(seed=0, options={"failure": {"type": "icing", "eta": 0.2, "onset_s": 0.0, "growth_s": 0.0}})
    stall = math.radians(14.0) * (1 + 0.2 * ICING_STALL_FACTOR)
    for _ in range(600):
        _, _, term, _, info = env.step(np.array([1, 1, -0.6, 0, 0, 0], np.float32))  # full nose-up elevator
        if term:
            break
    assert info["termination"] == "stall"
    assert stall < info["alpha"] < stall + math.radians(1.0)


def test_effectiveness_loss_scales_the_surface_and_nothing_else(params, normal_trim):
    d = damaged_params(params, {"type": "effectiveness_loss", "surface": "elevator", "effectiveness": 0.25})
    assert (d.CLde, d.CDde, d.Cmde) == pytest.approx((0.25 * params.CLde, 0.25 * params.CDde, 0.25 * params.Cmde))
    changed = [p.name for p in ParamIndex if getattr(d, p.name) != getattr(params, p.name)]
    assert sorted(changed) == ["CDde", "CLde", "Cmde"]
    du = np.zeros(6)
    du[2] = math.radians(2.0)
    q0 = (
        derivatives(normal_trim.x, normal_trim.u + du, params)[X.q]
        - derivatives(normal_trim.x, normal_trim.u, params)[X.q]
    )
    q1 = derivatives(normal_trim.x, normal_trim.u + du, d)[X.q] - derivatives(normal_trim.x, normal_trim.u, d)[X.q]
    assert q1 == pytest.approx(0.25 * q0, rel=1e-6)


@pytest.mark.parametrize("spec", FULL, ids=[s["type"] for s in FULL])
def test_damaged_aircraft_trims_in_level_flight(params, normal_trim, spec):
    d = damaged_params(params, spec)
    tr = trim_for_failures(d, normal_trim.condition, [], normal_trim.u)
    np.testing.assert_allclose(derivatives(tr.x, tr.u, d)[:9], 0.0, atol=1e-7)
    assert recoverable_after(params, normal_trim.condition, spec, normal_trim)[0]


def test_damage_raises_no_detection_flag_unless_generic_and_then_only_in_info():
    from fault_aircraft_env.task import O_FDI

    spec = [{"type": "icing", "eta": 0.1, "onset_s": 1.0}, {"type": "engine_out", "engine": 2, "onset_s": 2.0}]
    for mode in ("none", "generic"):
        env = FaultAircraftEnv(damage_detection=mode, detection="instant")
        _, info = env.reset(seed=0, options={"failure": spec})
        seen = []
        for _ in range(50):
            obs, _, _, _, info = env.step(np.zeros(6, np.float32))
            seen.append((info["t"], obs[O_FDI:].copy(), info.get("damage_detected")))
        flags = np.array([s[1] for s in seen])
        assert flags[:, [0, 2, 3, 4, 5]].max() == 0.0  # nothing but the engine's flag ever rises
        assert flags[-1, 1] == 1.0
        if mode == "none":
            assert all(s[2] is None for s in seen)
        else:
            assert [s[2] for s in seen] == [t >= 1.0 - 1e-9 for t, _, _ in seen]


def test_model_uncertainty_draws_the_aircraft_per_episode_and_controllers_keep_the_nominal(params):
    env = FaultAircraftEnv(model_uncertainty=0.1)
    env.reset(seed=4)
    a = env.unwrapped.task.aircraft[0]
    assert env.unwrapped.params is params  # what the controllers read
    nominal = params.packed()[list(UNCERTAIN)]
    assert np.all(a.packed()[list(UNCERTAIN)][nominal == 0.0] == 0.0)  # Ixz = 0 and the like stay 0
    finite = nominal != 0.0
    ratio = a.packed()[list(UNCERTAIN)][finite] / nominal[finite]
    assert 0.8 <= ratio.min() and ratio.max() <= 1.2 and np.std(ratio) > 0.03
    task = env.unwrapped.task
    np.testing.assert_allclose(derivatives(task.X[0], task.ACT[0], a)[:9], 0.0, atol=1e-6)  # starts trimmed
    env.reset(seed=4)
    assert env.unwrapped.task.aircraft[0] == a  # the same seed, the same aircraft
    env.reset(seed=5)
    assert env.unwrapped.task.aircraft[0] != a
    clean = FaultAircraftEnv()
    clean.reset(seed=4)
    assert clean.task.aircraft[0] is params


def test_batched_env_equals_single_envs_with_damage_and_model_uncertainty():
    n = 6
    kw = dict(TASKS["damage"], episode_s=3.0)
    venv = gym.make_vec("FaultAircraft-v0", num_envs=n, autoreset_mode="SameStep", **kw)
    singles = [fault_aircraft_env.make(**kw) for _ in range(n)]
    np.testing.assert_array_equal(venv.reset(seed=21)[0], [e.reset(seed=21 + i)[0] for i, e in enumerate(singles)])
    kinds = {s.unwrapped.task.failure_specs[0][0]["type"] for s in singles}
    assert kinds & set(DAMAGE_TYPES)
    rng = np.random.default_rng(2)
    for _ in range(70):  # past the 60-step episodes: resets draw new aircraft
        a = rng.uniform(-0.3, 0.3, (n, 6)).astype(np.float32)
        vobs, vr, vte, vtr, _ = venv.step(a)
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(a[i])
            assert r == vr[i] and te == vte[i] and tr == vtr[i]
            if te or tr:
                o, _ = e.reset()
            np.testing.assert_array_equal(vobs[i], o)


def test_sampler_draws_every_damage_type_within_its_ranges():
    s = FailureSampler(types=DAMAGE_TYPES)
    rng = np.random.default_rng(0)
    drawn = [s.sample(rng) for _ in range(200)]
    assert {d["type"] for d in drawn} == set(DAMAGE_TYPES)
    for d in drawn:
        parse_failures(d)  # each a valid spec
    with pytest.raises(FailureError, match=r"damage_ranges\['wing_tip_loss'\]: span_fraction = 0.9"):
        FailureSampler(types=DAMAGE_TYPES, damage_ranges={"wing_tip_loss": {"span_fraction": (0.1, 0.9)}})


@pytest.mark.parametrize(
    "spec, message",
    [
        ({"type": "effectiveness_loss", "surface": "elevator", "effectiveness": 1.5}, r"effectiveness = 1.5: allowed"),
        ({"type": "wing_tip_loss", "side": "up", "span_fraction": 0.2}, r"side = 'up': allowed sides"),
        (
            {"type": "wing_tip_loss", "side": "left", "span_fraction": 0.9},
            r"span_fraction = 0.9: allowed .* \[0, 0.5\]",
        ),
        ({"type": "icing", "eta": float("nan")}, r"eta = nan: allowed"),
        ({"type": "cg_shift", "dx_m": 5.0}, r"dx_m = 5.0: allowed .* \[-2, 2\]"),
        ({"type": "vertical_tail_loss", "fraction": 0.5, "onset_s": -1.0}, r"onset_s = -1.0"),
        ({"type": "icing", "eta": 0.1, "growth": 3.0}, r"unknown key\(s\) \['growth'\]"),
        ({"type": "vertical_tail_loss"}, r"needs \['fraction'\]"),
        ([{"type": "icing", "eta": 0.1}, {"type": "icing", "eta": 0.2}], r"two failures of the same icing"),
    ],
)
def test_bad_damage_specs_are_refused_at_reset_naming_the_value(spec, message):
    env = FaultAircraftEnv()
    env.reset(seed=0)
    before = env.task.X.copy()
    with pytest.raises(FailureError, match=message):
        env.reset(seed=1, options={"failure": spec})
    np.testing.assert_array_equal(env.task.X, before)  # a failed reset leaves the env as it was


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"model_uncertainty": 0.5}, r"model_uncertainty = 0.5 must be a relative scatter in \[0, 0.3\]"),
        ({"model_uncertainty": float("nan")}, r"model_uncertainty = nan"),
        ({"damage_detection": "yes"}, r"damage_detection = 'yes': allowed 'none' or 'generic'"),
        ({"failure_types": ("icng",)}, r"failure type 'icng' is unknown"),
    ],
)
def test_bad_damage_settings_are_refused_at_make(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("FaultAircraft-v0", **kwargs)


def test_damage_suite_holds_each_type_alone_and_combined_in_calm_air_and_turbulence():
    suite = load_suite("damage")
    assert len(suite["scenarios"]) >= 100
    cells = set()
    for sc in suite["scenarios"]:
        specs = sc["failure"] if isinstance(sc["failure"], list) else [sc["failure"]]
        kinds = [s["type"] for s in specs]
        assert kinds[0] in DAMAGE_TYPES
        cells.add((kinds[0], kinds[1] if len(kinds) > 1 else "none", "turbulence" in sc["env_kwargs"]))
    assert len(cells) == len(DAMAGE_TYPES) * 4 * 2
    assert sum("model_uncertainty" in sc["env_kwargs"] for sc in suite["scenarios"]) == len(cells)
    val = load_suite("validation_damage")
    assert not {sc["seed"] for sc in val["scenarios"]} & {sc["seed"] for sc in suite["scenarios"]}


def test_every_reset_with_wide_model_uncertainty_finds_a_trimmed_aircraft():
    """An aircraft drawn with no trimmable start is drawn again with the start: at the largest
    scatter allowed, an autoreset once raised deep in a training run."""
    env = FaultAircraftEnv(**(TASKS["damage"] | {"model_uncertainty": 0.3}))
    for seed in (645, 7937, 8955, *range(20)):  # the first three drew an untrimmable aircraft first
        env.reset(seed=seed)
        task = env.task
        np.testing.assert_allclose(derivatives(task.X[0], task.ACT[0], task.aircraft[0])[:9], 0.0, atol=1e-6)
    env.reset(
        seed=5, options={"initial": {"altitude_m": 6000.0, "mach": 0.5}}
    )  # a fixed start: the aircraft trims there
    np.testing.assert_allclose(derivatives(env.task.X[0], env.task.ACT[0], env.task.aircraft[0])[:9], 0.0, atol=1e-6)
