"""A run's record (agents/run_config.py): every schema read, and what it cannot mean refused."""

import json

import pytest

from fault_aircraft_env.agents import train_cli as train


def test_the_run_config_reads_every_schema_and_refuses_what_it_cannot_mean(tmp_path):
    """config.json has one reader: the zoo's schema-0 files (no schema key) read with their
    validation settings recovered from the command line; a newer schema, an unknown key or a
    bad value is refused naming it; a written config reads back equal."""
    from pathlib import Path

    from fault_aircraft_env.agents.run_config import SCHEMA, RunConfig
    from fault_aircraft_env.baselines import PolicyError

    zoo = Path(__file__).parents[1] / "agents" / "zoo"
    old = RunConfig.read(zoo / "ppo_residual_lqr_soft_stab_hard" / "s0")
    assert "schema" not in json.loads((zoo / "ppo_residual_lqr_soft_stab_hard/s0/config.json").read_text())
    assert (old.schema, old.eval_scenarios, old.eval_freq) == (SCHEMA, 20, 1_000_000)  # from its command
    assert old.residual == "lqr_soft_stab" and old.task == "hard" and old.lib == "sb3"
    old.write(tmp_path)
    assert RunConfig.read(tmp_path) == old
    doc = old.to_json()
    for change, message in [
        ({"schema": SCHEMA + 1}, rf"schema = {SCHEMA + 1}; this package reads schemas 0-{SCHEMA}"),
        ({"select_last": -1}, r"select_last = -1 must be an integer >= 0"),
        ({"selection": [1]}, r"selection = \[1\] must be a JSON object or null"),
        ({"eval_scenario": 5}, r"unknown key\(s\) \['eval_scenario'\]"),
        ({"n_envs": 0}, r"n_envs = 0 must be an integer >= 1"),
        ({"residual": "pid"}, r"residual = 'pid'"),
        ({"env_kwargs": {"episode_s": -1.0}}, r"env_kwargs: .*episode_s"),
    ]:
        with pytest.raises(PolicyError, match=message):
            RunConfig.from_json(doc | change, "x/config.json")
    assert not RunConfig("ppo").finished and RunConfig("ppo", timesteps_done=5, interrupted=False).finished
    # schema 1 had no final selection: best/ was the best score during training
    one = {k: v for k, v in doc.items() if k != "select_last"} | {"schema": 1}
    assert RunConfig.from_json(one).select_last == 0


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("task", "evil", "task = 'evil'; allowed: default, hard"),
        ("n_envs", 10**9, "n_envs = 1000000000: allowed is at most 4096"),
    ],
)
def test_a_resumed_config_with_a_bad_task_or_batch_is_refused_naming_it(tmp_path, capsys, key, value, message):
    import shutil
    from pathlib import Path

    run = tmp_path / "run"
    shutil.copytree(Path(__file__).parents[1] / "agents" / "zoo" / "ppo" / "s0", run)
    doc = json.loads((run / "config.json").read_text())
    (run / "config.json").write_text(json.dumps(doc | {key: value}))
    assert train.main(["--algo", "ppo", "--resume", str(run), "--log-dir", str(tmp_path / "runs")]) == 2
    assert message in capsys.readouterr().err
