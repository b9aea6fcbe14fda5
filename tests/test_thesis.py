"""The thesis reproduction command: crash times and open-loop survival (docs/aircraft.md).

Tolerances: the reference run of docs/aircraft.md gives 146.2 s (engine-out, 46.2 s after the
failure) and 35.1 s after the rudder jam at dt = 0.02 s, printed to 0.1 s; dt = 0.01 s
moves them by 0.03 s, so 0.15 s covers both rounding and integrator differences. The
thesis itself says "144 s" and "30 s", read off its figures, so those are only checked
to within a few seconds as docs/aircraft.md documents (crash 46 s vs 44 s, 35 s vs ~30 s).
"""

import json

import pytest

from fault_aircraft_env.thesis import main, reproduce


@pytest.fixture(scope="module")
def numbers():
    return reproduce()[0]


def test_crash_times(numbers):
    c = numbers["crash_after_failure_s"]
    assert c["engine_out"] == pytest.approx(46.2, abs=0.15)
    assert c["rudder_jam"] == pytest.approx(35.1, abs=0.15)
    assert 40.0 < c["engine_out"] < 50.0  # thesis: "crashes in 144 seconds" (failure at 100 s)
    assert 28.0 < c["rudder_jam"] < 37.0  # thesis: "crash in 30 s"


def test_open_loop_trims_stabilise(numbers):
    assert numbers["open_loop_trim_survives"] == {"engine_out": True, "rudder_jam": True}
    f = numbers["open_loop_final"]
    # stabilised (altitude within 50 m), drifting sideways (thesis Fig. 4.2, 4.7)
    assert abs(f["engine_out"]["altitude_m"] - 4000.0) < 50.0
    assert abs(f["rudder_jam"]["altitude_m"] - 4000.0) < 50.0
    assert f["engine_out"]["y_E_m"] < -1000.0 and f["rudder_jam"]["y_E_m"] < -1000.0


@pytest.mark.slow
def test_command_writes_json_and_figures(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--json", str(tmp_path / "t.json")]) == 0
    d = json.loads((tmp_path / "t.json").read_text())
    for key in ("normal", "engine_out", "engine_out_phi0", "rudder_jam"):
        assert set(d[key]) >= {"dT1", "dT2", "de_deg", "da_deg", "dr_deg", "ih_deg", "alpha_deg", "beta_deg", "phi_deg"}
    assert d["engine_out_phi0"]["dT2"] == pytest.approx(0.600453, abs=2e-6)
    assert (tmp_path / "thesis_ch4_engine_out.png").stat().st_size > 10_000
    assert (tmp_path / "thesis_ch4_rudder_jam.png").stat().st_size > 10_000
    assert "rudder-jam dT1" in capsys.readouterr().out
