"""``train.py --lib sbx``: SBX (JAX) runs in the same folders, YAML and evaluate path as SB3's."""

import json

import numpy as np
import pytest
from test_training import _train_args

import evaluate
import train
from agents.loading import load_agent
from fault_aircraft_env.env import FaultAircraftEnv


def test_sb3_only_options_are_refused_with_sbx_naming_them(tmp_path, capsys):
    # SAC's YAML turns CAPS on; SBX has no CAPS, so the run would silently chatter
    assert train.main(_train_args("sac", 64, 1, tmp_path, ["--lib", "sbx"])) == 2
    err = capsys.readouterr().err
    assert "--lib sbx: caps = " in err and "caps=null" in err
    assert train.main(_train_args("sac", 64, 1, tmp_path, ["caps=null", "--lib", "sbx", "--residual", "lqr"])) == 2
    assert "--residual lqr exists for SB3 models only" in capsys.readouterr().err
    both = ["caps=null", "critic_warmup=10", "--lib", "sbx", "--residual", "lqr"]
    assert train.main(_train_args("sac", 64, 1, tmp_path, both)) == 2
    assert "critic_warmup = 10, --residual lqr exist for SB3 models only" in capsys.readouterr().err
    assert train.main(_train_args("a2c", 64, 4, tmp_path, ["--lib", "sbx"])) == 2
    assert "SBX has no A2C" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # refused before any folder was made


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_an_sbx_run_trains_reloads_evaluates_and_resumes_only_as_sbx(tmp_path, algo, capsys):
    pytest.importorskip("sbx")
    n_envs = 4 if algo == "ppo" else 1
    extra = ["caps=null", "--lib", "sbx"]  # CAPS is in both YAMLs and exists for SB3 models only
    assert train.main(_train_args(algo, 256, n_envs, tmp_path, extra)) == 0
    (run,) = [p for p in tmp_path.iterdir() if p.name.startswith(algo)]
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["lib"] == "sbx" and cfg["sbx_version"] and cfg["jax_version"] and cfg["timesteps_done"] >= 256

    # the evaluate path loads it as SBX, and its actions are the model's own on the normalised observation
    env = FaultAircraftEnv(episode_s=10.0)
    agent = load_agent(run / "model.zip", env=env)
    assert type(agent.model).__module__.startswith("sbx.")
    obs, _ = env.reset(seed=3)
    a, _ = agent.predict(obs)
    b, _ = agent.model.predict(agent.normalize(obs.astype(np.float32)), deterministic=True)
    np.testing.assert_array_equal(a, b)
    out = tmp_path / "e.json"
    args = ["--policy", str(run / "model.zip"), "--episodes", "1", "--json", str(out), "--no-progress"]
    assert evaluate.main(args) == 0
    assert len(json.loads(out.read_text())["policies"][str(run / "model.zip")]["episodes"]) == 1

    # a resume keeps the library; asking for the other one is refused, naming both
    capsys.readouterr()
    resume = ["--algo", algo, "--resume", str(run), "--total-timesteps", "64", "--log-dir", str(tmp_path / "r")]
    assert train.main([*resume, "--lib", "sb3", "--no-progress"]) == 2
    assert "is a sbx run; --lib sb3 cannot continue it" in capsys.readouterr().err
