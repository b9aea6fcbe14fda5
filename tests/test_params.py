"""The aircraft data file loads into SI/radian parameters; bad files are named errors."""

import math
import re
import shutil
from pathlib import Path

import pytest

from fault_aircraft_env.params import ParamsError, load_params

DATA = Path(__file__).parents[1] / "fault_aircraft_env" / "data" / "thesis_transport.toml"


def test_units_are_converted_once(params):
    assert params.de_max == pytest.approx(math.radians(20.0), rel=1e-15)
    assert params.surface_rate == pytest.approx(math.radians(40.0), rel=1e-15)
    assert params.toe_in == pytest.approx(0.038876447)
    # docs/aircraft.md derived ratios at 4000 m, Mach 0.5 (qbar = 10787.0 Pa)
    q = 10787.0
    assert q * params.S / params.m == pytest.approx(18.7195, rel=1e-4)
    assert q * params.S * params.b / params.Ixx == pytest.approx(33.415, rel=1e-4)
    assert q * params.S * params.cbar / params.Iyy == pytest.approx(1.5395, rel=1e-4)
    assert q * params.S * params.b / params.Izz == pytest.approx(8.545, rel=1e-4)


def test_polar_constants_are_consistent(params):
    # K = CDa / (2 CL1 CLa) and CD0 = CD1 - K CL1^2 (docs/aircraft.md, source D)
    assert params.K_polar == pytest.approx(params.CDa / (2 * params.CL1 * params.CLa), rel=1e-4)
    assert params.CD0 == pytest.approx(params.CD1 - params.K_polar * params.CL1**2, rel=1e-4)


def test_packed_vector_is_frozen(params):
    v = params.packed()
    with pytest.raises(ValueError):
        v[0] = 1.0


def _edit(tmp_path, pattern, repl):
    text = DATA.read_text()
    new, n = re.subn(pattern, repl, text, count=1, flags=re.M)
    assert n == 1, pattern
    f = tmp_path / "a.toml"
    f.write_text(new)
    return f


def test_user_file_with_same_schema_loads(tmp_path):
    f = tmp_path / "mine.toml"
    shutil.copy(DATA, f)
    p = load_params(f)
    assert p.m == pytest.approx(72030.75)


@pytest.mark.parametrize(
    ("pattern", "repl", "message"),
    [
        (r"^m = .*$", "", "missing key 'm'"),
        (r'^m = \{ value = 72030.75, unit = "kg"', 'm = { value = 72030.75, unit = "lbs"', "unknown unit 'lbs'"),
        (r'^m = \{ value = 72030.75, unit = "kg"', 'm = { value = 72030.75, unit = "deg"', "allowed for this key"),
        (r"^m = \{ value = 72030.75", "m = { value = -5.0", "m = -5.0 must be positive"),
        (r"^Ixz = \{ value = 0.0", "Ixz = { value = 5e6", "not positive definite"),
        (r"^b = \{ value = 31.419209", 'b = { value = "wide"', "non-numeric value"),
        (r"^de_max = \{ value = 20.0", "de_max = { value = -40.0", "de_min"),
        (r"^CLa = ", "CLx = ", "missing key 'CLa'"),
        # found by testing from outside: a traceback (unhashable unit), or a file that loads and
        # then ends every episode at its first step
        (r'^m = \{ value = 72030.75, unit = "kg"', 'm = { value = 72030.75, unit = ["kg"]', "a unit is a string"),
        (r'^m = \{ value = 72030.75, unit = "kg"', 'm = { value = 72030.75, unit = {u = "kg"}', "a unit is a string"),
        (r"^nz_min = \{ value = -1.0", "nz_min = { value = 3.0", "nz_min = 3.0 must be below nz_max"),
        (r"^\[meta\]$", 'meta = "x"\n[meta_old]', "[meta] must be a table"),
    ],
)
def test_bad_files_name_the_key(tmp_path, pattern, repl, message):
    with pytest.raises(ParamsError, match=re.escape(message)):
        load_params(_edit(tmp_path, pattern, repl))


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(ParamsError, match="does not exist"):
        load_params(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[mass\nm = 3")
    with pytest.raises(ParamsError, match="not valid TOML"):
        load_params(bad)


def test_unknown_key_is_rejected(tmp_path):
    f = _edit(tmp_path, r"^\[mass\]$", '[mass]\nmass_typo = { value = 1.0, unit = "kg" }')
    with pytest.raises(ParamsError, match="unknown key 'mass_typo'"):
        load_params(f)
