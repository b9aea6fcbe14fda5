"""benchmarks/bench_train.py: its variants build what they say, and bad input is refused."""

import json
import runpy
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _bench_train():
    return SimpleNamespace(**runpy.run_path(str(ROOT / "benchmarks" / "bench_train.py")))


@pytest.mark.parametrize(("lib", "fused"), [("sb3", True), ("sb3-adam", False), ("sb3-caps", True)])
def test_each_sb3_variant_times_the_optimizer_it_names(lib, fused):
    # train.py's fused Adam for SB3 models, SB3's own for sb3-adam (agents/training.py::with_fused_adam)
    got = _bench_train().measure(lib, "sac", 1, 16, None, {"n_envs": 1}, warm_steps=32)
    assert got["fused_adam"] is fused and got["env_sps"] > 0 and got["grad_sps"] > 0


def test_an_sbx_measurement_reports_no_fused_adam():
    """In a process of its own, as the benchmark runs each: JAX's threads in this one would
    make the later tests' forks unsafe."""
    pytest.importorskip("sbx")
    code = (
        "import json, runpy; m = runpy.run_path('benchmarks/bench_train.py'); "
        "print(json.dumps(m['measure']('sbx', 'sac', 1, 16, None, {'n_envs': 1}, warm_steps=32)))"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.splitlines()[-1])
    assert got["fused_adam"] is False and got["env_sps"] > 0


def test_an_unknown_library_is_refused_naming_the_allowed_ones(capsys):
    with pytest.raises(SystemExit):
        _bench_train().main(["--lib", "sb3,moon"])
    assert "--lib 'moon': allowed sb3, sbx, sb3-caps, sb3-adam" in capsys.readouterr().err
