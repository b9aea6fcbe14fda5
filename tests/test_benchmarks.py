"""The benchmark scripts: bench_train.py's variants build what they say, bench_cold_start.py names its
stages, and bad input is refused."""

import pytest
from script_loader import load_script


def _bench_train():
    return load_script("benchmarks/bench_train.py")


@pytest.mark.parametrize(
    ("lib", "fused", "caps"), [("sb3", True, False), ("sb3-adam", False, False), ("sb3-caps", True, True)]
)
def test_each_sb3_variant_times_the_optimizer_and_caps_it_names(lib, fused, caps):
    # train.py's fused Adam for SB3 models, SB3's own for sb3-adam (agents/training.py::with_fused_adam)
    got = _bench_train().measure(lib, "sac", 1, 16, None, {"n_envs": 1}, warm_steps=32)
    assert got["fused_adam"] is fused and got["caps"] is caps and got["env_sps"] > 0 and got["grad_sps"] > 0


def test_caps_for_sbx_is_refused_for_other_than_sac_and_tqc(capsys):
    with pytest.raises(SystemExit):
        _bench_train().main(["--algo", "td3", "--lib", "sbx,sbx-caps"])
    assert "--lib sbx-caps --algo td3: CAPS exists for SBX's SAC and TQC only" in capsys.readouterr().err


def test_an_unknown_library_is_refused_naming_the_allowed_ones(capsys):
    with pytest.raises(SystemExit):
        _bench_train().main(["--lib", "sb3,moon"])
    assert "--lib 'moon': allowed sb3, sbx, sb3-caps, sbx-caps, sb3-adam" in capsys.readouterr().err


def test_the_cold_start_bench_names_each_stage_and_refuses_bad_runs(capsys, monkeypatch):
    """The probe's timings map to the stages in the order a first run meets them, a failed probe
    says why, and a ``--runs`` that is no positive integer is refused naming the value (the
    probe itself is not run: on a clean clone its cold process would compile every kernel
    again)."""
    import subprocess

    bench = load_script("benchmarks/bench_cold_start.py")
    seen = {}

    def fake(cmd, env, **kw):
        seen["cache"] = env.get("NUMBA_CACHE_DIR")
        return subprocess.CompletedProcess(cmd, 0, stdout="numba says\n[0.5, 12, 13, 0, 5]\n", stderr="")

    monkeypatch.setattr(bench.subprocess, "run", fake)
    got = bench.stages("/tmp/empty")
    assert list(got) == list(bench.STAGES) and got["gym.make"] == 12 and seen["cache"] == "/tmp/empty"
    monkeypatch.setattr(bench.subprocess, "run", lambda cmd, **kw: subprocess.CompletedProcess(cmd, 1, "", "boom"))
    with pytest.raises(RuntimeError, match="the probe failed \\(exit 1\\):\nboom"):
        bench.stages(None)
    for bad in ("0", "x"):
        with pytest.raises(SystemExit):
            bench.main(["--runs", bad])
        assert f"--runs {bad}: allowed is an integer >= 1" in capsys.readouterr().err
