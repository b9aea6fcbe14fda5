"""Linear models: numerical Jacobians against the algebraic small-perturbation model and
Table 2.3, and the modes against the ranges of docs/aircraft.md."""

import numpy as np
import pytest

from fault_aircraft_env.dynamics import derivatives
from fault_aircraft_env.linearize import (
    dimensional_derivatives,
    linearize,
    modes,
    small_perturbation_model,
    to_stability_axes,
)
from fault_aircraft_env.trim import trim_rudder_jam

# Table 2.3 (thesis), decoded; speed derivatives (X_u, Z_u, M_u) are left out because the
# model has no Mach or thrust-speed dependence (their Table 2.2 inputs are unresolved).
TABLE_2_3 = {
    "X_alpha": 5.0223,
    "X_de": -0.2371,
    "X_ih": -0.4263,
    "Z_alpha": -100.9535,
    "Z_alphadot": -0.7805,
    "Z_q": -2.6678,
    "Z_de": -10.8811,
    "Z_ih": -22.8459,
    "M_alpha": -2.9950,
    "M_alphadot": -0.2385,
    "M_q": -0.7513,
    "M_de": -3.3248,
    "M_ih": -6.9808,
    "Y_beta": -19.2741,
    "Y_p": -0.1707,
    "Y_r": 1.4201,
    "Y_dr": 6.7953,
    "L_beta": -6.9588,
    "L_p": -1.4148,
    "L_r": 0.9281,
    "L_da": 2.1516,
    "L_dr": 1.4899,
    "N_beta": 1.4182,
    "N_p": -0.0702,
    "N_r": -0.3236,
    "N_da": -0.0253,
    "N_dr": -1.7305,
}


def test_dimensional_derivatives_match_table_2_3(params):
    d = dimensional_derivatives(params, qbar=10787.0, U1=162.289)
    for k, v in TABLE_2_3.items():
        # 0.3 %: Table 2.2 prints 4-5 digits and N_dr, X_de differ from it by 0.25 %;
        # Cnda = -0.003 has one significant digit, so N_da gets 2 %
        tol = 0.02 if k == "N_da" else 3e-3
        assert d[k] == pytest.approx(v, rel=tol), k


def test_numerical_matches_algebraic(params, normal_trim):
    lm = linearize(params, normal_trim)
    sp = small_perturbation_model(params, normal_trim)
    A, B = to_stability_axes(*lm.longitudinal, normal_trim.values["alpha"], "lon")
    np.testing.assert_allclose(A, sp["lon"][0], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(B, sp["lon"][1], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(lm.lateral[0], sp["lat"][0], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(lm.lateral[1], sp["lat"][1], rtol=1e-4, atol=1e-5)


def test_jacobian_against_finite_differences(params):
    tr = trim_rudder_jam(params)
    lm = linearize(params, tr)
    rng = np.random.default_rng(0)
    for _ in range(5):
        dx = rng.normal(0, 1e-4, 12) * [10, 10, 10, 1, 1, 1, 1, 1, 1, 100, 100, 100]
        du = rng.normal(0, 1e-4, 6)
        lin = lm.A @ dx + lm.B @ du
        nonlin = derivatives(tr.x + dx, tr.u + du, params) - derivatives(tr.x, tr.u, params)
        np.testing.assert_allclose(lin, nonlin, atol=1e-7 + 1e-3 * np.abs(nonlin).max())


def test_modes_in_aircraft_md_ranges(params, normal_trim):
    m = modes(linearize(params, normal_trim))
    assert m["short_period"]["wn"] == pytest.approx(1.84, abs=0.01)
    assert m["short_period"]["zeta"] == pytest.approx(0.44, abs=0.01)
    assert m["phugoid"]["period_s"] == pytest.approx(79.0, abs=1.0)
    assert m["phugoid"]["zeta"] == pytest.approx(0.04, abs=0.005)
    assert m["dutch_roll"]["wn"] == pytest.approx(1.40, abs=0.01)
    assert m["dutch_roll"]["zeta"] == pytest.approx(0.12, abs=0.005)
    assert m["roll"]["time_constant_s"] == pytest.approx(0.66, abs=0.01)
    assert m["spiral"]["time_constant_s"] == pytest.approx(61.0, abs=1.0)  # positive: stable
