"""Trims: thesis Tables 4.2 and 4.4, invariants, and the errors for impossible trims.

Which numbers are calibrated (K) and which are independent (I), from docs/aircraft.md:
the normal dT, ih; engine-out dT2, de; rudder-jam dT1, de, da were used to calibrate
Cm0, Tmax_SL, yT, zT, toe_in and A_inlet, so they must match the thesis to the
digits printed (tolerance: half a unit of the last printed digit, plus 1e-6 for the
solver). Engine-out da, dr and rudder-jam dT2 are independent predictions: they are
checked against the reference run of docs/aircraft.md to 1e-4 and against the thesis with the
gap docs/aircraft.md documents (engine-out da 0.09 deg, dr 0.015 deg; dT2 1e-6).
"""

import math

import numpy as np
import pytest

from fault_aircraft_env.damage import damaged_params
from fault_aircraft_env.dynamics import derivatives
from fault_aircraft_env.failures import parse_failures
from fault_aircraft_env.state import Ctrl
from fault_aircraft_env.trim import (
    FlightCondition,
    TrimError,
    post_failure_setup,
    recoverable_after,
    recovery_after,
    trim,
    trim_elevator_jam,
    trim_engine_out,
    trim_for_failures,
    trim_longitudinal,
    trim_normal,
    trim_rudder_jam,
)

deg = math.degrees


def _assert_equilibrium(params, tr):
    xdot = derivatives(tr.x, tr.u, params, tr.thrust_available)
    assert np.max(np.abs(xdot[:9])) < 1e-8
    assert abs(xdot[11]) < 1e-6  # level flight


def test_normal_trim_table_4_2(params, normal_trim):
    s = normal_trim.summary_deg()
    assert s["dT1"] == pytest.approx(0.236145, abs=2e-6)  # K
    assert s["dT2"] == pytest.approx(0.236145, abs=2e-6)  # K
    assert s["ih_deg"] == pytest.approx(-1.1, abs=0.05)  # K: thesis prints -1.1
    assert s["ih_deg"] == pytest.approx(-1.09895, abs=1e-5)  # reference run
    assert s["alpha_deg"] == pytest.approx(3.0584, abs=1e-4)
    assert abs(s["da_deg"]) < 1e-9 and abs(s["dr_deg"]) < 1e-9
    _assert_equilibrium(params, normal_trim)


def test_engine_out_trim_beta0_table_4_2(params):
    tr = trim_engine_out(params, engine=1, setup="beta0")
    s = tr.summary_deg()
    assert s["dT1"] == 0.0
    assert s["dT2"] == pytest.approx(0.600284, abs=2e-6)  # K (reference run)
    assert s["dT2"] == pytest.approx(0.600453, abs=2e-4)  # thesis, set-up difference
    assert s["de_deg"] == pytest.approx(4.02424, abs=1e-5)  # K
    assert s["de_deg"] == pytest.approx(4.021679, abs=3e-3)
    assert s["da_deg"] == pytest.approx(1.56510, abs=1e-4)  # I, reference run
    assert s["da_deg"] == pytest.approx(1.479276, abs=0.09)  # I, thesis
    assert s["dr_deg"] == pytest.approx(-2.28194, abs=1e-4)  # I, reference run
    assert s["dr_deg"] == pytest.approx(-2.296550, abs=0.015)  # I, thesis
    assert s["phi_deg"] == pytest.approx(1.755, abs=1e-3)
    assert s["beta_deg"] == 0.0
    _assert_equilibrium(params, tr)


def test_engine_out_trim_phi0_setup(params):
    # the set-up the thesis text describes; docs/aircraft.md: beta -1.23, da -1.75, dr -3.25 deg
    s = trim_engine_out(params, setup="phi0").summary_deg()
    assert s["dT2"] == pytest.approx(0.600453, abs=2e-6)  # thesis Table 4.2 digit for digit
    assert s["de_deg"] == pytest.approx(4.021679, abs=1e-5)
    assert s["beta_deg"] == pytest.approx(-1.23, abs=0.005)
    assert s["da_deg"] == pytest.approx(-1.75, abs=0.005)
    assert s["dr_deg"] == pytest.approx(-3.25, abs=0.005)


def test_engine_out_trims_mirror(params):
    a = trim_engine_out(params, engine=1).summary_deg()
    b = trim_engine_out(params, engine=2).summary_deg()
    assert b["dT1"] == pytest.approx(a["dT2"], abs=1e-9)
    for k in ("da_deg", "dr_deg", "phi_deg"):
        assert b[k] == pytest.approx(-a[k], abs=1e-7)
    for k in ("de_deg", "alpha_deg"):
        assert b[k] == pytest.approx(a[k], abs=1e-7)


def test_rudder_jam_trim_table_4_4(params):
    tr = trim_rudder_jam(params)
    s = tr.summary_deg()
    assert s["dT1"] == pytest.approx(0.458154, abs=2e-6)  # K
    assert s["dT2"] == pytest.approx(0.014137, abs=3e-6)  # I
    assert s["de_deg"] == pytest.approx(4.002206, abs=1e-6)  # K
    assert s["da_deg"] == pytest.approx(1.114162, abs=1e-6)  # K
    assert s["beta_deg"] == pytest.approx(0.7696, abs=1e-4)
    assert s["dr_deg"] == pytest.approx(2.0)
    _assert_equilibrium(params, tr)


@pytest.mark.parametrize("de_deg", [8.0, 0.0])
def test_elevator_jam_trims(params, de_deg):
    tr = trim_elevator_jam(params, de=math.radians(de_deg))
    _assert_equilibrium(params, tr)
    # the stabilizer takes over: Cmde de + Cmih ih is unchanged from the normal trim
    n = trim_normal(params)
    s = tr.summary_deg()
    lhs = params.Cmde * tr.u[2] + params.Cmih * tr.u[5]
    assert lhs == pytest.approx(params.Cmde * n.u[2] + params.Cmih * n.u[5], abs=2e-5)
    assert s["dT1"] == pytest.approx(s["dT2"], abs=1e-9)


def test_3dof_trims_agree_with_6dof(params, normal_trim):
    nr = trim_longitudinal(params, method="newton")
    gs = trim_longitudinal(params, method="gauss_seidel")
    for tr in (nr, gs):
        assert tr.values["alpha"] == pytest.approx(normal_trim.values["alpha"], abs=1e-9)
        assert tr.u[5] == pytest.approx(normal_trim.u[5], abs=1e-9)
        assert tr.u[0] == pytest.approx(normal_trim.u[0], abs=1e-9)
    assert gs.iterations > nr.iterations  # Gauss-Seidel converges linearly


def test_trim_over_flight_conditions(params):
    for h, M in ((0.0, 0.3), (2000.0, 0.4), (8000.0, 0.6), (10000.0, 0.7)):
        tr = trim_normal(params, FlightCondition(altitude_m=h, mach=M))
        _assert_equilibrium(params, tr)


def test_climbing_trim(params):
    tr = trim(
        params,
        FlightCondition(gamma=math.radians(2.0)),
        free=("alpha", "ih", "dT1", "dT2", "da", "dr"),
        fixed={"de": math.radians(4.0)},
    )
    xdot = derivatives(tr.x, tr.u, params)
    assert np.max(np.abs(xdot[:6])) < 1e-8
    assert xdot[11] == pytest.approx(162.289 * math.sin(math.radians(2.0)), rel=1e-5)


def test_infeasible_trim_names_the_limit(params):
    # one engine cannot hold Mach 0.5 level at 11 km: the live throttle saturates
    with pytest.raises(TrimError, match=r"dT2 = .* outside its travel \[0, 1\]"):
        trim_engine_out(params, FlightCondition(altitude_m=11000.0, mach=0.6))
    # a hard-over rudder cannot be trimmed out with the aileron and throttles
    with pytest.raises(TrimError, match="outside its travel"):
        trim_rudder_jam(params, dr=math.radians(25.0))
    with pytest.raises(TrimError, match="exactly 6 free"):
        trim(params, free=("alpha", "ih"))
    with pytest.raises(TrimError, match="unknown trim variable 'flaps'"):
        trim(params, free=("alpha", "ih", "dT1", "dT2", "da", "flaps"))


def test_solver_outcomes_become_errors_that_say_why(params):
    """Each way the compiled Newton solve can end without a trim is a TrimError naming it."""
    free = ("alpha", "ih", "dT1", "dT2", "da", "dr")
    # a shut-down engine's throttle moves nothing: its Jacobian column is zero
    with pytest.raises(TrimError, match="Jacobian is singular \\(least effective variable: 'dT1'\\)"):
        trim(params, free=free, fixed={"de": math.radians(4.0)}, thrust_available=(0.0, 1.0))
    # a non-finite start: no step can reduce a NaN residual
    with pytest.raises(TrimError, match="trim diverged at iteration 1"):
        trim(params, free=free, fixed={"de": math.radians(4.0)}, initial={"alpha": math.nan})
    # one iteration is not enough from the default start
    with pytest.raises(TrimError, match="did not converge in 1 iterations"):
        trim(params, free=free, fixed={"de": math.radians(4.0)}, max_iter=1)


def test_post_failure_setup_rules(params, normal_trim):
    free, fixed, k = post_failure_setup(
        [__import__("fault_aircraft_env.failures", fromlist=["x"]).EngineFailure(engine=1)], normal_trim.u
    )
    assert set(free) == {"alpha", "de", "dT2", "da", "dr", "phi"} and fixed["beta"] == 0.0 and k == (0.0, 1.0)
    tr = trim_for_failures(params, None, {"type": "rudder_jam", "angle_deg": 2.0}, normal_trim.u)
    assert tr.u[0] == pytest.approx(trim_rudder_jam(params, ih=normal_trim.u[5]).u[0], abs=1e-9)
    with pytest.raises(TrimError, match="no pitch effector"):
        trim_for_failures(
            params,
            None,
            [{"type": "elevator_jam", "angle_deg": 0.0}, {"type": "stabilizer_jam", "angle_deg": 0.0}],
            normal_trim.u,
        )


def test_partial_engine_loss_trims_in_closed_form_and_at_the_throttle_limit(params, normal_trim):
    from fault_aircraft_env.failures import EngineFailure

    # 30 % left: a running engine does not windmill, so the symmetric aircraft trims with the
    # failed engine's throttle raised until its thrust equals the normal trim's: dT1 * 0.3 = dT.
    # Exact up to the solver's tolerance (1e-9 on the accelerations).
    tr = trim_for_failures(params, None, [EngineFailure(engine=1, thrust_remaining=0.3)], normal_trim.u)
    dT = normal_trim.u[0]
    assert tr.u[0] * 0.3 == pytest.approx(dT, abs=1e-7) and tr.u[1] == pytest.approx(dT, abs=1e-7)
    assert abs(tr.u[3]) < 1e-9 and abs(tr.u[4]) < 1e-9 and abs(tr.values["phi"]) < 1e-9
    # 10 % left would need dT1 = 2.36: the throttle is held at full and phi is freed in its
    # place (before the fix the retry freed both beta and phi, 7 unknowns, and the failure
    # was labelled unrecoverable)
    failure = [EngineFailure(engine=1, thrust_remaining=0.1)]
    assert recoverable_after(params, None, failure, normal_trim) == (True, "")
    tr = trim_for_failures(params, None, failure, normal_trim.u)
    assert tr.u[0] == 1.0 and "phi" in tr.free and "dT1" not in tr.free and tr.values["beta"] == 0.0
    assert tr.residual < 1e-9
    # the live engine supplies the rest, and the yaw from the asymmetry is trimmed with a
    # small bank toward the live engine and opposite rudder (signs as the full engine-out trim)
    full = trim_engine_out(params, engine=1)
    assert 0.0 < tr.u[1] < full.u[1]
    assert np.sign(tr.values["phi"]) == np.sign(full.values["phi"]) and np.sign(tr.u[4]) == np.sign(full.u[4])


def test_recovery_finds_the_steady_flight_a_pilot_would_and_it_is_one(params, normal_trim):
    # a rudder jammed 7.8 deg has no trim at the cruise condition (the rudder's travel is
    # spent), but one exists descending 1000 m over 80 s, banked and sideslipping
    jam = {"type": "rudder_jam", "angle_deg": 7.8, "onset_s": 10.0}
    cond = normal_trim.condition
    rec = recovery_after(params, cond, jam, normal_trim, 80.0, 1000.0)
    assert not recoverable_after(params, cond, jam, normal_trim)[0]
    assert rec.recoverable and not rec.trimmable_at_condition
    assert math.asin(1000.0 / (rec.airspeed_m_s * 80.0)) >= -rec.gamma > 0.0
    # what it records is a steady flight of the jammed aircraft within its limits
    found = FlightCondition(altitude_m=cond.altitude_m, mach=None, airspeed_m_s=rec.airspeed_m_s, gamma=rec.gamma)
    tr = trim_for_failures(params, found, jam, normal_trim.u)
    assert tr.values["phi"] == pytest.approx(rec.phi, abs=1e-6) and tr.values["beta"] == pytest.approx(
        rec.beta, abs=1e-6
    )
    assert tr.u[Ctrl.dr] == pytest.approx(math.radians(7.8))
    assert np.max(np.abs(derivatives(tr.x, tr.u, params)[:9])) < 1e-8  # straight and steady, descending
    assert rec.trim_deg()["gamma_deg"] == round(math.degrees(rec.gamma), 3)
    # a weak elevator with the c.g. a metre aft: no trim with the stabilizer where it was,
    # one with the stabilizer retrimmed, at the same speed
    weak = [
        {"type": "effectiveness_loss", "surface": "elevator", "effectiveness": 0.15, "onset_s": 10.0},
        {"type": "cg_shift", "dx_m": -1.2, "onset_s": 10.0},
    ]
    rec = recovery_after(params, cond, weak, normal_trim, 80.0, 1000.0)
    assert rec.recoverable and not rec.trimmable_at_condition and rec.airspeed_m_s == cond.airspeed
    assert not recoverable_after(params, cond, weak, normal_trim)[0]
    assert damaged_params(params, parse_failures(weak)).Cmde == pytest.approx(0.15 * params.Cmde)
    # a rudder jammed 8 deg with an engine out: no steady flight anywhere, and the reason says
    # where it was searched and what stops it at the condition
    lost = [jam | {"angle_deg": 8.0}, {"type": "engine_out", "engine": 1, "onset_s": 10.0}]
    rec = recovery_after(params, cond, lost, normal_trim, 80.0, 1000.0)
    assert not rec.recoverable and rec.trim_deg() is None
    assert "no steady flight at 60-250 m/s" in rec.reason and "at the pre-failure condition: no trim" in rec.reason
    # no altitude to lose: only level flight counts
    assert recovery_after(params, cond, jam, normal_trim, 80.0, 0.0).gamma in (None, 0.0)
