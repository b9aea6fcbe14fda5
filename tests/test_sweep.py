"""Sweeps of training runs (agents/sweep.py): their checks, and which finished run is taken for a spec."""

import json
import re

import pytest

from fault_aircraft_env.agents.training import load_hyperparams


def test_sweep_checks_the_seed_range_before_expanding_it():
    import time

    from fault_aircraft_env.agents.sweep import parse_seeds

    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="999999999999 is not below 1000000000"):
        parse_seeds("0-999999999999", limit=1_000_000_000)
    with pytest.raises(ValueError, match="20001 seeds in 0-20000; allowed are at most 10000 runs"):
        parse_seeds("0-20000")
    assert time.perf_counter() - t0 < 1.0  # nothing was built (it once took 23.8 GB)
    assert parse_seeds("0-2,5") == [0, 1, 2, 5]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--cpus-per-run", "inf"], "--cpus-per-run inf: allowed is a finite number > 0"),
        (["--gpus-per-run", "nan"], "--gpus-per-run nan: allowed is a finite number >= 0"),
        (["--residual-scale", "5", "--residual", "lqr"], r"--residual-scale 5.0: allowed is a number in \(0, 1\]"),
        (["--eval-scenarios", "121"], "--eval-scenarios 121: the validation suites have 120 scenarios"),
        (["--seeds", "0-999999999999"], "is not below 1000000000"),
        (["--address", "127.0.0.1:1"], "cannot reach a Ray cluster at 127.0.0.1:1"),
    ],
)
def test_sweep_refuses_bad_settings_at_once(tmp_path, capsys, args, message):
    from fault_aircraft_env.agents import sweep_cli as sweep

    try:
        rc = sweep.main(["--algo", "sac", "--log-dir", str(tmp_path / "out"), *args])
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    assert rc == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


def test_a_sweep_skips_only_a_finished_run_with_every_setting_the_same(tmp_path):
    """Each setting that changes a run keeps a finished run from being taken for it (the
    residual scale once did not)."""
    from fault_aircraft_env.agents.sweep import RunSpec, completed_run
    from fault_aircraft_env.suites import TASKS

    spec = RunSpec(
        "sac", 3, total_timesteps=1000, residual="lqr", residual_scale=0.3, hyperparams={"gamma": 0.98}, lib="sb3"
    )
    run = tmp_path / "sac_res-lqr_s3"
    run.mkdir()
    (run / "model.zip").write_bytes(b"PK")
    yaml_env = dict(load_hyperparams("sac").get("env_kwargs", {}) or {})
    cfg = {
        "algo": "sac",
        "seed": 3,
        "task": "default",
        "total_timesteps": 1000,
        "env_kwargs": json.loads(json.dumps(TASKS["default"] | yaml_env)),
        "residual": "lqr",
        "residual_scale": 0.3,
        # as train.py records it: the YAML's trim-offset penalty, a plain agent's, left out of a residual run
        "hyperparams": load_hyperparams("sac", {"gamma": 0.98}) | {"trim_offset_penalty": 0.0},
        "n_envs": 1,
        "interrupted": False,
        "timesteps_done": 1000,
    }
    (run / "config.json").write_text(json.dumps(cfg))
    assert completed_run(tmp_path, spec) == run
    import dataclasses

    for change in (
        {"residual_scale": 0.1},
        {"residual_scale": None},  # train.py's default, 0.1
        {"residual": "sdre"},
        {"task": "hard"},
        {"hyperparams": {"gamma": 0.99}},
        {"env_kwargs": {"sensor_noise": 0.01}},
        {"total_timesteps": 2000},
        {"seed": 4},
    ):
        assert completed_run(tmp_path, dataclasses.replace(spec, **change)) is None, change
    cfg["interrupted"] = True
    (run / "config.json").write_text(json.dumps(cfg))
    assert completed_run(tmp_path, spec) is None  # an interrupted run is never taken as finished
