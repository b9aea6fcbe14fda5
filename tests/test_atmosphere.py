"""ISA against the standard table (ICAO / US 1976, geopotential altitude)."""

import numpy as np
import pytest

from fault_aircraft_env.atmosphere import isa

# h [m], T [K], p [Pa], rho [kg/m^3]  (US Standard Atmosphere 1976 tables, 6 digits)
TABLE = [
    (0.0, 288.15, 101325.0, 1.22500),
    (1000.0, 281.65, 89874.6, 1.11164),
    (2000.0, 275.15, 79495.2, 1.00649),
    (4000.0, 262.15, 61640.2, 0.819129),
    (5000.0, 255.65, 54019.9, 0.736116),
    (11000.0, 216.65, 22632.1, 0.363918),
    (15000.0, 216.65, 12044.6, 0.193674),
    (20000.0, 216.65, 5474.89, 0.0880349),
    (25000.0, 221.65, 2511.02, 0.0394658),
    (32000.0, 228.65, 868.019, 0.0132250),
]


@pytest.mark.parametrize(("h", "T", "p", "rho"), TABLE)
def test_isa_table(h, T, p, rho):
    a = isa(h)
    assert a["T"] == pytest.approx(T, abs=0.005)
    assert a["p"] == pytest.approx(p, rel=2e-5)  # table rounding at 6 digits
    assert a["rho"] == pytest.approx(rho, rel=2e-5)


def test_thesis_condition():
    # docs/aircraft.md: at 4000 m, Mach 0.5: U1 = 162.289 m/s, rho = 0.81913, qbar = 10787.0 Pa
    a = isa(4000.0)
    U1 = 0.5 * a["a"]
    assert U1 == pytest.approx(162.289, abs=5e-4)
    assert a["rho"] == pytest.approx(0.81913, abs=5e-6)
    assert 0.5 * a["rho"] * U1**2 == pytest.approx(10787.0, abs=0.1)


def test_vectorised_and_range():
    out = isa(np.array([0.0, 11000.0]))
    assert out["T"].shape == (2,)
    with pytest.raises(ValueError, match="outside the modelled atmosphere"):
        isa(40000.0)
    with pytest.raises(ValueError, match="outside"):
        isa(float("nan"))
