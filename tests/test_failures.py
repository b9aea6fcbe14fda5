"""Failure specs: parsing, validation messages, combination and seeded sampling."""

import math

import numpy as np
import pytest

from fault_aircraft_env.failures import (
    EngineFailure,
    FailureError,
    FailureSampler,
    SurfaceJam,
    compile_failures,
    failures_to_spec,
    parse_failures,
)


def test_round_trip_and_combination(params):
    spec = [
        {"type": "engine_out", "engine": 2, "onset_s": 3.0, "ramp_s": 5.0, "thrust_remaining": 0.25},
        {"type": "rudder_jam", "angle_deg": 2.0, "onset_s": 4.0},
    ]
    fs = parse_failures(spec)
    assert fs == (EngineFailure(2, 3.0, 5.0, 0.25), SurfaceJam("rudder", 4.0, math.radians(2.0)))
    assert parse_failures(failures_to_spec(fs)) == fs
    row = compile_failures(fs, params)
    assert row[3:6].tolist() == [3.0, 5.0, 0.25]
    assert parse_failures({"type": "none"}) == ()


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"type": "wing_loss"}, "failure type 'wing_loss' is unknown; allowed types"),
        ({"type": "engine_out", "engine": 3}, "engine = 3: allowed engines are 1 (left) and 2 (right)"),
        ({"type": "engine_out"}, "needs 'engine'"),
        (
            {"type": "engine_out", "engine": 1, "thrust_remaining": 1.5},
            "thrust_remaining = 1.5: allowed is a number in [0, 1]",
        ),
        (
            {"type": "rudder_jam", "angle_deg": 45.0},
            "rudder jam angle 45 deg is outside the rudder's travel [-30, 30] deg",
        ),
        ({"type": "elevator_jam", "angle_deg": float("nan")}, "angle_deg = nan"),
        ({"type": "rudder_jam", "angle_deg": 1.0, "onset_s": -1.0}, "onset_s = -1.0"),
        ({"type": "rudder_jam", "angle": 1.0}, "unknown key(s) ['angle']"),
        ("rudder", "must be a dict"),
        (
            [{"type": "rudder_jam", "angle_deg": 1.0}, {"type": "rudder_jam", "angle_deg": 2.0}],
            "two failures of the same rudder",
        ),
    ],
)
def test_bad_specs_say_what_is_allowed(params, spec, message):
    with pytest.raises(FailureError) as exc:
        compile_failures(parse_failures(spec), params)
    assert message in str(exc.value)


@pytest.mark.parametrize("probabilities", [None, (0.3, 0.25, 0.25, 0.1, 0.1)])
def test_sampler_draws_the_type_as_generator_choice_does(probabilities):
    """The sampler's type draw skips Generator.choice's per-call checks; it must draw the
    same types and leave the generator where choice leaves it."""
    types = ("engine_out", "rudder_jam", "elevator_jam", "aileron_jam", "stabilizer_jam")
    s = FailureSampler(types=types, probabilities=probabilities)
    for seed in range(300):
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        got = [s._draw_type(a) for _ in range(4)]
        want = [types[int(b.choice(len(types), p=probabilities))] for _ in range(4)]
        assert got == want
        assert a.random() == b.random()


def test_sampler_is_seeded_and_covers_types(params):
    s = FailureSampler()
    a = [s.sample(np.random.default_rng(7)) for _ in range(3)]
    b = [s.sample(np.random.default_rng(7)) for _ in range(3)]
    assert a == b
    rng = np.random.default_rng(0)
    kinds = {s.sample(rng)["type"] for _ in range(200)}
    assert kinds == {"engine_out", "rudder_jam", "elevator_jam"}
    for _ in range(200):
        compile_failures(parse_failures(s.sample(rng)), params)  # every draw is valid


def test_only_a_shut_down_engine_windmills(params, normal_trim):
    """Windmilling drag (thesis eq. 2.32) belongs to a shut-down engine; an engine still running
    at reduced thrust has none. Exact identities of the model, to rounding."""
    from fault_aircraft_env.dynamics import derivatives
    from fault_aircraft_env.failures import engine_state
    from fault_aircraft_env.state import Y

    x, u = normal_trim.x, normal_trim.u.copy()
    # a running engine at 30 % thrust and throttle d is exactly a healthy engine at throttle 0.3 d
    scaled = u.copy()
    scaled[0] *= 0.3
    np.testing.assert_allclose(
        derivatives(x, u, params, (0.3, 1.0)), derivatives(x, scaled, params, (1.0, 1.0)), rtol=0, atol=1e-12
    )
    # a shut-down engine: the change from a healthy engine at idle is the -x drag
    # C_wm A_inlet qbar at z = 0: u_dot changes by -D/m, to 1e-5 relative, because u_dot
    # also enters alpha_dot (a 2e-6 effect at trim); q_dot only through Cm_alphadot
    idle = u.copy()
    idle[0] = 0.0
    f_h, y_h = derivatives(x, idle, params, (1.0, 1.0), with_outputs=True)
    f_w, y_w = derivatives(x, idle, params, (0.0, 1.0), with_outputs=True)
    drag = params.C_wm * params.A_inlet * y_h[Y.qbar]
    d = f_w - f_h
    assert d[0] == pytest.approx(-drag / params.m, rel=1e-5)
    V = y_h[Y.V]
    d_ad = y_w[Y.alpha_dot] - y_h[Y.alpha_dot]
    q_dot = y_h[Y.qbar] * params.S * params.cbar / params.Iyy * params.cbar / (2 * V) * params.Cmad * d_ad
    assert d[4] == pytest.approx(q_dot, rel=1e-6)
    # over time: a full loss windmills more as it spools down; a partial loss never does
    full = compile_failures([EngineFailure(engine=1, onset_s=10.0, ramp_s=5.0)], params)
    part = compile_failures([EngineFailure(engine=2, onset_s=10.0, ramp_s=5.0, thrust_remaining=0.3)], params)
    assert engine_state(full, 5.0) == (1.0, 1.0, 0.0, 0.0)
    assert engine_state(full, 12.5) == pytest.approx((0.5, 1.0, 0.5, 0.0))
    assert engine_state(full, 20.0) == (0.0, 1.0, 1.0, 0.0)
    assert engine_state(part, 20.0) == pytest.approx((1.0, 0.3, 0.0, 0.0))


def test_hydraulic_loss_floats_three_surfaces_freezes_the_stabilizer_and_trims_at_another_speed():
    from fault_aircraft_env.dynamics import derivatives
    from fault_aircraft_env.failures import COMPOSITE_TYPES, HYDRAULIC_TRAIL_RAD
    from fault_aircraft_env.params import default_params
    from fault_aircraft_env.trim import FlightCondition, TrimError, recovery_after, trim_for_failures, trim_normal

    parts = parse_failures({"type": "hydraulic_loss", "onset_s": 7.0})
    assert "hydraulic_loss" in COMPOSITE_TYPES and all(isinstance(f, SurfaceJam) and f.onset_s == 7.0 for f in parts)
    assert {f.surface: f.angle_rad for f in parts} == HYDRAULIC_TRAIL_RAD | {"stabilizer": None}
    with pytest.raises(FailureError, match=r"unknown key\(s\) \['angle_deg'\] for failure type 'hydraulic_loss'"):
        parse_failures({"type": "hydraulic_loss", "angle_deg": 2.0})
    params = default_params()
    cruise = trim_normal(params, FlightCondition())
    freeze = {5: float(cruise.u[5])}
    with pytest.raises(TrimError, match="no pitch effector"):  # not at the cruise speed ...
        trim_for_failures(params, cruise.condition, parts, cruise.u, freeze)
    rec = recovery_after(params, cruise.condition, parts, cruise, 80.0, 1000.0)  # ... but at another
    assert rec.recoverable and not rec.trimmable_at_condition
    assert params.V_min < rec.airspeed_m_s < cruise.condition.airspeed
    tr = rec.trim
    assert tr is not None and tr.condition.airspeed == rec.airspeed_m_s and "V" in tr.free
    assert np.max(np.abs(derivatives(tr.x, tr.u, params, tr.thrust_available)[:9])) < 1e-8
    np.testing.assert_allclose(tr.u[2:5], 0.0, atol=1e-12)  # the floating surfaces at their trail position
    assert tr.u[5] == pytest.approx(cruise.u[5])  # the stabilizer where it stood


def test_a_frontier_sampler_draws_each_family_whole():
    from fault_aircraft_env.failures import FRONTIER_FAMILIES

    rng = np.random.default_rng(5)
    for family in FRONTIER_FAMILIES:
        spec = FailureSampler(types=(family,), onset_range_s=(5.0, 20.0)).sample(rng)
        parts = parse_failures(spec)
        assert len(parts) == (4 if family == "hydraulic_loss" else 2) and 5.0 <= parts[0].onset_s <= 20.0
    with pytest.raises(FailureError, match="allowed types and families"):
        FailureSampler(types=("tip_and_engines",))
