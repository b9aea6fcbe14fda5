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
