"""Sweeps and evaluation on Ray (the ``cluster`` extra): a tiny local instance, as CI runs it."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fault_aircraft_env.agents import evaluate_cli as evaluate
from fault_aircraft_env.agents import sweep_cli as sweep
from fault_aircraft_env.agents.sweep import parse_seeds

pytest.importorskip("ray")
ROOT = Path(__file__).parents[1]
TINY = ["--total-timesteps", "128", "--n-envs", "2", "--eval-freq", "1000000000", "--eval-scenarios", "1"]
TINY += ["--select-last", "0"]
TINY += ["--env-kwargs", '{"episode_s": 5.0}', "--hyperparams", "n_steps=64", "batch_size=64", "n_epochs=1"]
TINY += ["policy_kwargs={net_arch: [8, 8]}"]


@pytest.fixture(scope="module")
def ray_running():
    """One local Ray for this module's in-process tests, which join it as a user's running cluster
    (each would start and stop its own for seconds); starting and stopping one is the Ctrl-C
    test's, whose sweep runs in a process of its own."""
    import ray

    from fault_aircraft_env.runners import ray_init

    assert ray_init(None)
    yield
    ray.shutdown()


def test_seed_ranges_parse_and_bad_ones_are_refused():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4] and parse_seeds("0,2,5-6") == [0, 2, 5, 6] and parse_seeds("3") == [3]
    for bad in ("4-2", "x", "-1"):
        with pytest.raises(ValueError, match="--seeds"):
            parse_seeds(bad)


@pytest.mark.slow
def test_a_sweep_runs_on_ray_makes_ordinary_run_folders_and_resumes(tmp_path, capsys, ray_running):
    log = tmp_path / "runs"
    assert sweep.main(["--algo", "ppo", "--seeds", "0-1", "--log-dir", str(log), *TINY]) == 0
    runs = sorted(log.iterdir())
    assert len(runs) == 2
    cfgs = [json.loads((r / "config.json").read_text()) for r in runs]
    assert sorted((c["algo"], c["seed"]) for c in cfgs) == [("ppo", 0), ("ppo", 1)]
    for r, c in zip(runs, cfgs, strict=True):  # what train.py would have written, command included
        assert (r / "model.zip").is_file() and not c["interrupted"] and c["timesteps_done"] >= 128
        assert c["command"].startswith(f"python train.py --algo {c['algo']} --seed {c['seed']} --total-timesteps 128")
    capsys.readouterr()
    # the same command again: every run is done, none is trained again
    assert sweep.main(["--algo", "ppo", "--seeds", "0-1", "--log-dir", str(log), *TINY]) == 0
    assert capsys.readouterr().out.count("skip ") == 2 and len(list(log.iterdir())) == 2


def test_bad_sweeps_fail_before_ray_starts(tmp_path, capsys):
    for args, message in (
        (["--algo", "dqn"], "--algo 'dqn': allowed are"),
        (["--algo", "ppo", "--seeds", "1-0"], "--seeds '1-0'"),
        (["--algo", "ppo", "--seeds", "1000000000"], "training seeds must lie below"),
        (["--algo", "ppo,sac", "--hyperparams", "n_epochs=3"], "['n_epochs'] are not taken by SAC"),
    ):
        try:
            code = sweep.main([*args, "--log-dir", str(tmp_path / "r")])
        except SystemExit as exc:
            code = exc.code
        assert code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_evaluation_on_ray_equals_one_process(tmp_path, ray_running):
    out = {}
    for name, extra in (("one", ["--workers", "1"]), ("ray", ["--backend", "ray"])):
        out[name] = tmp_path / f"{name}.json"
        args = ["--policy", "lqr,none", "--suite", "thesis", "--json", str(out[name]), "--no-progress", *extra]
        assert evaluate.main(args) == 0
    a, b = (json.loads(out[k].read_text()) for k in ("one", "ray"))
    assert a["policies"] == b["policies"]  # every episode; only timing and the command differ


@pytest.mark.slow
def test_ctrl_c_stops_the_sweep_and_leaves_no_worker(tmp_path):
    log = tmp_path / "runs"
    long = [a if a != "128" else "100000000" for a in TINY]
    proc = subprocess.Popen(
        [sys.executable, str(ROOT / "sweep.py"), "--algo", "ppo", "--seeds", "0-1", "--log-dir", str(log), *long],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_default_sigint,
    )
    deadline = time.time() + 180
    while len(list(log.glob("*/config.json"))) < 2 and time.time() < deadline:  # both runs are training
        time.sleep(0.5)
    assert len(list(log.glob("*/config.json"))) == 2
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    deadline = time.time() + 30
    while _ray_processes(proc.pid) and time.time() < deadline:
        time.sleep(0.5)
    assert not _ray_processes(proc.pid)
    # no half-written run folder is left for a rerun to find beside its own (issue 32)
    assert [d.name for d in log.iterdir() if not (d / "model.zip").is_file()] == []


def _ray_processes(session: int) -> list[int]:
    """Processes of the sweep's session (its Ray workers and daemons) still alive."""
    out = subprocess.run(["ps", "-eo", "pid=,sid=,stat="], capture_output=True, text=True).stdout.split("\n")
    return [
        int(p) for p, sid, st in (line.split() for line in out if line.strip()) if int(sid) == session and "Z" not in st
    ]


def _default_sigint() -> None:
    """In the child: Ctrl-C's default action, whatever the test runner inherited (a shell
    starts background jobs with SIGINT ignored, and Python keeps an ignored SIGINT)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_a_retried_run_resumes_from_its_furthest_checkpoint(tmp_path):
    """A retried task (its worker died mid-run) continues from the run's furthest checkpoint,
    not from step 0, and the sweep then counts the run as done."""
    from fault_aircraft_env.agents.sweep import RunSpec, _train_task, completed_run, resumable_checkpoint

    spec = RunSpec(
        "ppo",
        3,
        total_timesteps=512,
        n_envs=2,
        env_kwargs={"episode_s": 5.0},
        hyperparams={"n_steps": 64, "batch_size": 64, "n_epochs": 1, "policy_kwargs": {"net_arch": [8, 8]}},
        eval_freq=10**9,
        eval_scenarios=1,
        checkpoint_freq=256,
    )
    log = tmp_path / "runs"
    first = Path(_train_task(spec, str(log), "cpu", 1))
    # make it a run whose worker was killed between checkpoints: no final model or checkpoint, no end record
    import shutil

    (first / "model.zip").unlink()
    for ckpt in (first / "checkpoints").iterdir():
        if int(ckpt.name.split("_")[1]) >= 512:
            shutil.rmtree(ckpt)
    cfg = json.loads((first / "config.json").read_text())
    for key in ("timesteps_done", "interrupted", "train_wall_s", "train_wall_total_s"):
        cfg.pop(key, None)
    (first / "config.json").write_text(json.dumps(cfg))
    assert completed_run(log, spec) is None
    path, steps = resumable_checkpoint(log, spec)
    assert path.parent.parent.name == "checkpoints" and 256 <= steps < 512
    second = Path(_train_task(spec, str(log), "cpu", 1))
    resumed = json.loads((second / "config.json").read_text())
    assert resumed["resumed_from"] == str(path) and resumed["timesteps_done"] >= 512
    assert resumed["total_timesteps"] == 512 - steps  # only the rest was trained
    assert completed_run(log, spec) == second


def test_a_sweep_takes_the_library_and_refuses_what_it_cannot_train_before_ray_starts(tmp_path, capsys):
    from fault_aircraft_env.agents.sweep import RunSpec, _matches

    log = tmp_path / "runs"
    assert sweep.main(["--algo", "ppo", "--lib", "sbx", "--seeds", "0", "--log-dir", str(log)]) == 2  # PPO's CAPS
    assert "--lib sbx: caps = " in capsys.readouterr().err and not log.exists()
    assert sweep.main(["--algo", "a2c,ppo", "--lib", "sbx", "--seeds", "0", "--log-dir", str(log)]) == 2
    assert "SBX has no A2C" in capsys.readouterr().err
    # each algorithm's own default: PPO's residual runs, SAC's (SBX by default) is refused, naming --lib sb3
    assert sweep.main(["--algo", "ppo,sac", "--residual", "lqr", "--seeds", "0", "--log-dir", str(log)]) == 2
    assert "SAC trains with SBX unless --lib sb3 is given; --residual lqr" in capsys.readouterr().err
    spec = RunSpec("ppo", 0, total_timesteps=128, lib="sbx", hyperparams={"caps": None})  # SBX's PPO has no CAPS
    assert spec.argv()[-2:] == ["--lib", "sbx"]
    from fault_aircraft_env.agents.run_config import RunConfig
    from fault_aircraft_env.agents.training import load_hyperparams

    doc = {"algo": "ppo", "seed": 0, "task": "default", "total_timesteps": 128, "env_kwargs": {}}
    cfg = RunConfig.from_json(doc | {"hyperparams": load_hyperparams("ppo", {"caps": None})})  # before the key: SB3
    assert _matches(cfg.replace(lib="sbx"), spec) and not _matches(cfg, spec)  # an SB3 run is not this run
    sb3 = RunConfig.from_json(doc | {"hyperparams": load_hyperparams("ppo")})
    assert _matches(sb3, RunSpec("ppo", 0, total_timesteps=128))
