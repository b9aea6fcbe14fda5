"""The final selection of a run's best/ (agents/selection.py): its rule, its swap, and train.py's
and the CLI's use of it on tiny runs."""

import csv
import json
import shutil

import pytest

from fault_aircraft_env.agents import selection
from fault_aircraft_env.agents import train_cli as train
from fault_aircraft_env.agents.run_config import SCHEMA, RunConfig
from fault_aircraft_env.suites import load_suite
from tests.test_training import _train_args


def _folder(path, steps):
    path.mkdir(parents=True)
    (path / "model.zip").write_bytes(b"not read: run_suite is replaced")
    RunConfig(algo="sac", total_timesteps=1000, timesteps_done=steps).write(path)
    return path


def test_the_most_survived_wins_then_the_higher_score_then_the_later(tmp_path, monkeypatch):
    # (survived of 4, mean score) per candidate: b survives most though a scores more; c ties b
    # on survival and scores less; d ties b on both and is later, so d wins
    made = {"a": (2, 90.0), "b": (4, 50.0), "c": (4, 40.0), "d": (4, 50.0)}
    steps = {"a": 100, "b": 200, "c": 300, "d": 400}
    folders = [_folder(tmp_path / k, steps[k]) for k in made]

    def fake_run_suite(specs, suite, factory, env_overrides=None):
        out = {}
        for spec in specs:
            n, score = made[spec.split("/")[-2]]
            out[spec] = [
                {"survived": i < n, "score": score if i < n else 0.0, "recoverable": True, "failure_type": "x"}
                for i in range(4)
            ]
        return out

    monkeypatch.setattr(selection, "run_suite", fake_run_suite)
    monkeypatch.setattr(selection, "score_policy", lambda rows: {"summary": _summary(rows)})
    winner, rows = selection.select_best(folders, "validation")
    assert winner == tmp_path / "d"
    assert [r["chosen"] for r in rows] == [False, False, False, True]
    assert [r["survival"] for r in rows] == [0.5, 1.0, 1.0, 1.0]
    assert rows[0]["scenarios"] == len(load_suite("validation")["scenarios"])
    made["d"] = (3, 99.0)  # survives less than b: b wins whatever d scores
    winner, _ = selection.select_best(folders, "validation")
    assert winner == tmp_path / "b"


def _summary(rows):
    survived = [r for r in rows if r["survived"]]
    return {"survival_rate": len(survived) / len(rows), "score": sum(r["score"] for r in rows) / len(rows)}


def test_replace_best_swaps_in_a_copy_and_a_failed_copy_keeps_the_old(tmp_path, monkeypatch):
    run = tmp_path / "run"
    _folder(run / "best", 100)
    winner = _folder(run / "candidates" / "step_300", 300)
    rows = [{"candidate": "step_300", "timesteps": 300, "chosen": True, "suite": "validation", "suite_version": 3}]
    run_cfg = RunConfig(algo="sac", total_timesteps=1000, timesteps_done=400, interrupted=False, train_wall_s=9.0)

    def broken_copy(src, dst):
        (dst / "model.zip").parent.mkdir(parents=True)
        raise OSError("disk full")

    monkeypatch.setattr(shutil, "copytree", broken_copy)
    with pytest.raises(OSError, match="disk full"):
        selection.replace_best(run, winner, rows, run_cfg)
    assert RunConfig.read(run / "best").timesteps_done == 100  # the old best/, whole
    assert not (run / "selection.csv").exists()
    monkeypatch.undo()
    selection.replace_best(run, winner, rows, run_cfg)
    best = RunConfig.read(run / "best")
    assert (best.timesteps_done, best.train_wall_s, best.selection["run_timesteps"]) == (300, 9.0, 400)
    assert winner.is_dir() and not (run / "best.new").exists() and not (run / "best.old").exists()
    assert next(csv.DictReader((run / "selection.csv").open()))["candidate"] == "step_300"


def _rows(run):
    return list(csv.DictReader((run / "selection.csv").open()))


def test_train_py_selects_best_and_the_cli_selects_again_from_checkpoints(tmp_path, capsys):
    # a score at 0, 64, ..., 256 (the end): the last two and the running best compete (the
    # options given last win over _train_args' --select-last 0 and --eval-freq)
    extra = ["--select-last", "2", "--eval-freq", "64", "--checkpoint-freq", "128"]
    assert train.main(_train_args("ppo", 256, 4, tmp_path, extra)) == 0
    (run,) = tmp_path.iterdir()
    rows = _rows(run)
    steps = [int(r["timesteps"]) for r in rows]
    assert steps[:2] == [192, 256] and len(rows) in (2, 3)  # the running best, unless it is one of them
    assert {r["suite"] for r in rows} == {"validation"}
    assert all(int(r["scenarios"]) == len(load_suite("validation")["scenarios"]) for r in rows)
    (chosen,) = [r for r in rows if r["chosen"] == "True"]
    best = RunConfig.read(run / "best")
    assert best.timesteps_done == int(chosen["timesteps"])
    # the chosen model carries its run's cost: the whole run's steps and wall time
    assert best.selection == {
        "suite": "validation",
        "suite_version": load_suite("validation")["version"],
        "candidates": steps,
        "run_timesteps": 256,
    }
    assert best.train_wall_s == RunConfig.read(run).train_wall_s > 0 and best.interrupted is False
    assert best.run_timesteps == 256 and best.schema == SCHEMA
    assert not (run / "candidates").exists()
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["select_last"] == 2 and cfg["timesteps_done"] == 256

    # the same choice made afterwards from the run's checkpoints (128, 256) and its best/
    (run / "selection.csv").unlink()
    assert selection.main([str(run), "--last", "2"]) == 0
    assert [int(r["timesteps"]) for r in _rows(run)][:2] == [128, 256]
    assert "* " in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        selection.main([str(run), "--last", "0"])
    assert exc.value.code == 2 and "--last 0: allowed is an integer >= 1" in capsys.readouterr().err
    shutil.rmtree(run / "checkpoints")
    with pytest.raises(SystemExit):
        selection.main([str(run)])
    assert "no checkpoints/step_N/ (train with --checkpoint-freq)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        selection.main([str(tmp_path)])
    assert "not a run folder (no config.json)" in capsys.readouterr().err


def test_a_failing_selection_leaves_the_run_saved_and_best_as_it_was(tmp_path, monkeypatch, capsys):
    from fault_aircraft_env.agents import training

    def broken(*args, **kwargs):
        raise RuntimeError("a bug in the selection")

    monkeypatch.setattr(training, "select_best", broken)
    assert train.main(_train_args("ppo", 128, 4, tmp_path, ["--select-last", "2"])) == 0
    (run,) = tmp_path.iterdir()
    assert RunConfig.read(run).finished and (run / "model.zip").is_file()
    assert RunConfig.read(run / "best").selection is None  # the running best, untouched
    assert not (run / "selection.csv").exists() and not (run / "candidates").exists()
    assert "the final selection failed" in capsys.readouterr().out
