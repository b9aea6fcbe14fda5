"""train.py end to end with tiny budgets, residual RL's zero start, and bad input."""

import csv
import json
import re
import zipfile

import numpy as np
import pytest

from fault_aircraft_env.agents import evaluate_cli as evaluate
from fault_aircraft_env.agents import train_cli
from fault_aircraft_env.agents import train_cli as train
from fault_aircraft_env.agents.loading import load_agent
from fault_aircraft_env.agents.training import TrainError, load_hyperparams

TINY = {
    "ppo": ["n_steps=64", "batch_size=64", "n_epochs=1"],
    "a2c": ["n_steps=8"],
    "sac": ["learning_starts=64", "batch_size=32", "buffer_size=1000"],
    "tqc": ["learning_starts=64", "batch_size=32", "buffer_size=1000"],
    "td3": ["learning_starts=64", "batch_size=32", "buffer_size=1000"],
    "ddpg": ["learning_starts=64", "batch_size=32", "buffer_size=1000"],
    "crossq": ["learning_starts=64", "batch_size=32", "buffer_size=1000"],
}
NETS = {"ppo": "policy_kwargs={net_arch: [16, 16]}", "a2c": "policy_kwargs={net_arch: [16, 16]}"}


def _train_args(algo, steps, n_envs, log_dir, extra=(), lib="sb3"):
    """train.py's arguments for a tiny run; ``lib`` None leaves the library to the default.
    SB3 unless told: most tests here read SB3 models (SBX's are in test_sbx.py)."""
    return [
        "--algo",
        algo,
        "--total-timesteps",
        str(steps),
        "--n-envs",
        str(n_envs),
        "--log-dir",
        str(log_dir),
        "--eval-freq",
        str(10**9),
        "--eval-scenarios",
        "1",
        "--select-last",  # the final selection has a test of its own (test_selection.py)
        "0",
        "--no-progress",
        *(["--lib", lib] if lib else []),
        "--env-kwargs",
        '{"episode_s": 10.0}',
        "--hyperparams",
        *TINY[algo],
        NETS.get(algo, "policy_kwargs={net_arch: [16, 16]}"),
        *extra,
    ]


def _train(tmp_path, algo, steps=256, n_envs=None, extra=()):
    n_envs = n_envs or (4 if algo in ("ppo", "a2c") else 1)
    args = _train_args(algo, steps, n_envs, tmp_path, extra)
    assert train.main(args) == 0
    (run,) = [p for p in tmp_path.iterdir() if p.name.startswith(algo)]
    return run


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "a2c", "sac", "tqc", "td3", "ddpg"])
def test_each_algorithm_trains_saves_reloads_and_evaluates(tmp_path, algo):
    run = _train(tmp_path, algo)
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["algo"] == algo and cfg["seed"] == 0 and cfg["timesteps_done"] >= 256 and cfg["residual"] is None
    assert cfg["command"].startswith("python train.py --algo " + algo)
    # the YAML's own env settings (rl-zoo's env_kwargs key) lie under the command line's
    yaml_env = load_hyperparams(algo).get("env_kwargs", {})
    assert cfg["env_kwargs"] == yaml_env | {"episode_s": 10.0}
    assert (run / "model.zip").is_file() and (run / "normalization.json").is_file()
    assert not list(run.rglob("*.pkl"))  # no pickle beside the model: loading it cannot run code
    assert (run / "best" / "model.zip").is_file() and (run / "eval.csv").is_file()
    import torch

    # SB3's Adam fused into one kernel (agents/training.py::with_fused_adam), kept on reload;
    # A2C's RMSprop as SB3 has it
    policy = load_agent(run / "model.zip").model.policy
    (opt_class,) = {type(m.optimizer) for m in policy.modules() if hasattr(m, "optimizer")}
    assert opt_class is (torch.optim.RMSprop if algo == "a2c" else torch.optim.Adam)
    assert all(
        bool(m.optimizer.defaults.get("fused")) is (algo != "a2c") for m in policy.modules() if hasattr(m, "optimizer")
    )
    out = tmp_path / "eval.json"
    assert (
        evaluate.main(
            [
                "--policy",
                str(run / "model.zip"),
                "--suite",
                "default",
                "--episodes",
                "2",
                "--json",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    eps = json.loads(out.read_text())["policies"][str(run / "model.zip")]["episodes"]
    assert len(eps) == 2


def test_fused_adam_is_the_default_only_where_nothing_else_is_asked_for():
    from fault_aircraft_env.agents.training import with_fused_adam

    fused = {"policy_kwargs": {"net_arch": [64, 64], "optimizer_kwargs": {"fused": True}}, "gamma": 0.99}
    assert with_fused_adam("sac", "sb3", {"policy_kwargs": {"net_arch": [64, 64]}, "gamma": 0.99}) == fused
    own = {"policy_kwargs": {"optimizer_kwargs": {"eps": 1e-5}}}
    for algo, lib, kwargs in [("sac", "sb3", own), ("a2c", "sb3", {}), ("sac", "sbx", {})]:
        assert with_fused_adam(algo, lib, kwargs) == kwargs


@pytest.mark.slow
@pytest.mark.parametrize(("base", "alone"), [("lqr", "lqr"), ("indi", "indi"), ("mpc", "mpc")])
def test_untrained_residual_agent_equals_its_base_controller(tmp_path, base, alone):
    # learning_starts above the budget: no gradient step, so the agent is still its zero start
    assert train.main(_train_args("sac", 64, 1, tmp_path, ["learning_starts=1000", "--residual", base])) == 0
    (run,) = list(tmp_path.iterdir())
    assert json.loads((run / "config.json").read_text())["residual"] == base
    out = tmp_path / "e.json"
    # --workers 2 (once: spawning workers costs more than the flights) from a process that has
    # loaded torch: forked workers would hang (spawn is used)
    workers = "2" if base == "lqr" else "1"
    argv = ["--policy", f"{alone},{run / 'model.zip'}", "--suite", "default", "--episodes", "2", "--workers", workers]
    assert evaluate.main([*argv, "--json", str(out), "--no-progress"]) == 0
    pol = json.loads(out.read_text())["policies"]
    flown = [e["score"] for e in pol[alone]["episodes"]]
    agent = [e["score"] for e in pol[str(run / "model.zip")]["episodes"]]
    assert agent == flown  # zero-initialised output: exactly the base controller
    from stable_baselines3 import SAC

    from fault_aircraft_env.agents.archive import load_model
    from fault_aircraft_env.agents.residual import RESIDUAL_EXTRA
    from fault_aircraft_env.task import N_OBS

    # it sees the base's action and state beside the observation
    assert load_model(SAC, run / "model.zip").observation_space.shape == (N_OBS + RESIDUAL_EXTRA,)


def test_zero_init_gives_exactly_zero_deterministic_output():
    from stable_baselines3 import PPO, SAC, TD3

    from fault_aircraft_env.agents.residual import zero_init_output
    from fault_aircraft_env.agents.vec_env import make_sb3_vec_env

    venv = make_sb3_vec_env(2)
    obs = np.random.default_rng(0).normal(size=(5, 28)).astype(np.float32)
    for cls in (SAC, TD3, PPO):
        kw = {"n_steps": 8, "batch_size": 8} if cls is PPO else {"buffer_size": 100}
        model = cls("MlpPolicy", venv, policy_kwargs={"net_arch": [8]}, **kw)
        zero_init_output(model)
        a, _ = model.predict(obs, deterministic=True)
        np.testing.assert_array_equal(a, 0.0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--algo", "dqn"], "invalid choice: 'dqn' (choose from 'sac', 'ppo'"),
        # found by testing from outside: each trained something it should not, or gave a traceback
        (["--algo", "ppo", "--checkpoint-freq", "-1"], "-1 is below 0"),
        (["--algo", "ppo", "--total-timesteps", "0"], "0 is below 1"),
        (["--algo", "ppo", "--total-timesteps", "-5"], "-5 is below 1"),
        (["--algo", "ppo", "--n-envs", "0"], "0 is below 1"),
        (["--algo", "ppo", "--eval-scenarios", "-3"], "-3 is below 1"),
        (["--algo", "ppo", "--eval-scenarios", "0"], "0 is below 1"),
        (["--algo", "ppo", "--eval-scenarios", "121"], "the validation suites have 120 scenarios"),
        (["--algo", "ppo", "--select-last", "-1"], "-1 is below 0"),
        (
            ["--algo", "sac", "--hyperparams", "learning_rate=abc"],
            "learning_rate = 'abc' for SAC: allowed",
        ),
        (["--algo", "sac", "--hyperparams", "batch_size=-1"], "batch_size = -1 for SAC: allowed is an integer >= 2"),
        (["--algo", "sac", "--hyperparams", "gamma=[1,2]"], "gamma = [1, 2] for SAC: allowed is a number in (0, 1]"),
        (
            ["--algo", "sac", "--hyperparams", "normalize_kwargs=5"],
            "['normalize_kwargs'] are not taken by SAC",
        ),
        (
            ["--algo", "sac", "--hyperparams", "normalize=5"],
            "normalize = 5 for SAC: allowed is true, false, or VecNormalize arguments",
        ),
        (["--algo", "ppo", "--env-kwargs", '{"colour": "red"}'], "unknown env setting(s) ['colour']"),
        (["--algo", "ppo", "--residual", "lqr", "--residual-scale", "3"], "--residual-scale 3.0: allowed is a number"),
        (["--algo", "sac", "--hyperparams", "n_epochs=3"], "['n_epochs'] are not taken by SAC"),
        (["--algo", "ppo", "--resume", "nowhere/model.zip"], "no such model file"),
        (["--algo", "ppo", "--seed", "1500000000"], "training seeds must be integers in [0, 1000000000)"),
        (["--algo", "ppo", "--env-kwargs", "{bad"], "--env-kwargs is not valid JSON"),
        (["--algo", "ppo", "--env-kwargs", '{"turbulence": "hurricane"}'], "turbulence = 'hurricane'"),
        (
            ["--algo", "sac", "--hyperparams", "potential_shaping=-1"],
            "potential_shaping = -1 for SAC: allowed is a number >= 0 (0: off)",
        ),
        (
            ["--algo", "ppo", "--hyperparams", "action_rate_penalty=nan"],
            "action_rate_penalty = 'nan' for PPO: allowed is a number >= 0 (0: off)",
        ),
        (
            ["--algo", "ppo", "--hyperparams", "residual_penalty=0.2"],
            "residual_penalty = 0.2 without --residual: it penalises a residual agent's correction",
        ),
        (
            ["--algo", "sac", "--residual", "lqr", "--hyperparams", "residual_penalty=-0.1"],
            "residual_penalty = -0.1 for SAC: allowed is a number >= 0 (0: off)",
        ),
        (
            ["--algo", "sac", "--hyperparams", "trim_offset_penalty=-0.1"],
            "trim_offset_penalty = -0.1 for SAC: allowed is a number >= 0 (0: off)",
        ),
        (
            ["--algo", "ppo", "--residual", "lqr", "--hyperparams", "trim_offset_penalty=0.1"],
            "trim_offset_penalty = 0.1 with --residual lqr: a residual agent's action is a correction",
        ),
        (
            [
                *("--algo", "sac", "--env-kwargs", '{"action_mode": "absolute"}'),
                *("--hyperparams", "trim_offset_penalty=0.1"),
            ],
            "trim_offset_penalty = 0.1 with action_mode = 'absolute'",
        ),
        (["--algo", "ppo", "--hyperparams", "critic_warmup=5"], "critic_warmup = 5 for PPO: it is an option"),
        (["--algo", "sac", "--hyperparams", "critic_warmup=0.5"], "critic_warmup = 0.5 for SAC: allowed is an integer"),
        (["--algo", "ppo", "--hyperparams", "caps={temporal: -1}"], "caps = {'temporal': -1} for PPO: allowed is null"),
        (["--algo", "sac", "--hyperparams", "caps={smooth: 1}"], "caps = {'smooth': 1} for SAC: allowed is null or a"),
        (["--algo", "tqc", "--hyperparams", "caps={spatial: -1}"], "caps = {'spatial': -1} for TQC: allowed is null"),
    ],
)
def test_bad_training_requests_fail_before_training(tmp_path, args, message, capsys):
    assert _exit_code([*args, "--log-dir", str(tmp_path), "--no-progress"]) == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # nothing was trained or written


def test_a_log_dir_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "runs"
    f.write_text("")
    assert _exit_code(["--algo", "ppo", "--log-dir", str(f), "--no-progress"]) == 2
    assert "is a file; allowed is a folder" in capsys.readouterr().err


def test_help_is_complete_and_does_not_import_torch():
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).parents[1]
    code = "import sys, train; train.main(['--help'])"
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True)
    assert "read without unpickling" in " ".join(out.stdout.split()) and "(default: runs)" in out.stdout
    code = "import sys, train\ntry: train.main(['--help'])\nexcept SystemExit: pass\nprint('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True)
    assert out.stdout.strip().endswith("False")


@pytest.mark.slow
def test_a_resumed_off_policy_run_refills_its_buffer_before_learning(tmp_path):
    """The replay buffer is not saved with the model; SB3 compares learning_starts with the
    step count, so without care a resumed SAC took gradient steps at once on a handful of
    transitions and collapsed. It must collect learning_starts transitions first."""
    from fault_aircraft_env.agents.archive import load_model
    from fault_aircraft_env.agents.loading import algo_class

    first = _train(tmp_path / "a", "sac", steps=256)  # learning_starts 64: it has learned
    before = load_model(algo_class("sac"), first / "model.zip")._n_updates
    assert before > 0

    def resume(run, steps, out):
        args = ["--algo", "sac", "--resume", str(run), "--total-timesteps", str(steps), "--log-dir", str(out)]
        args += ["--eval-freq", str(10**9), "--eval-scenarios", "1", "--select-last", "0", "--no-progress"]
        return train.main(args)

    assert resume(first, 48, tmp_path / "b") == 0  # fewer than learning_starts
    (second,) = list((tmp_path / "b").iterdir())
    assert load_model(algo_class("sac"), second / "model.zip")._n_updates == before
    assert resume(second, 128, tmp_path / "c") == 0  # past it: learning again
    (third,) = list((tmp_path / "c").iterdir())
    assert load_model(algo_class("sac"), third / "model.zip")._n_updates > before


def test_corrupt_resume_fails_before_training(tmp_path, capsys):
    bad = tmp_path / "ckpt"
    bad.mkdir()
    (bad / "model.zip").write_bytes(b"\x00garbage")
    (bad / "config.json").write_text(json.dumps({"algo": "ppo"}))  # a run's folder, with a corrupt model
    out = tmp_path / "runs"
    assert train.main(["--algo", "ppo", "--resume", str(bad), "--log-dir", str(out), "--no-progress"]) == 2
    assert "not an SB3 model" in capsys.readouterr().err
    assert not out.exists()


def test_hyperparameter_files_are_complete():
    for algo in ("ppo", "a2c", "sac", "tqc", "td3", "ddpg"):
        hp = load_hyperparams(algo)
        assert {"n_timesteps", "policy"} <= set(hp)
    with pytest.raises(TrainError, match="unknown algorithm"):
        load_hyperparams("her")


def _exit_code(args) -> int:
    try:
        return train.main(args)
    except SystemExit as exc:  # argparse's own errors
        return int(exc.code)


@pytest.mark.slow
def test_resume_continues_the_step_count_with_the_runs_seed(tmp_path):
    first = _train(tmp_path / "a", "ppo", extra=["--seed", "7"])
    done = json.loads((first / "config.json").read_text())["timesteps_done"]
    resumed = ["--resume", str(first), "--eval-freq", "128"]
    assert train.main(_train_args("ppo", 256, 4, tmp_path / "b", resumed)) == 0
    (second,) = list((tmp_path / "b").iterdir())
    cfg = json.loads((second / "config.json").read_text())
    assert cfg["timesteps_done"] >= 512 and cfg["resumed_from"] == str(first / "model.zip")
    # validation continues from the resumed count: the resumed model once, then one score per
    # eval_freq steps (before the fix, a score at every step until a count from 0 caught up)
    steps = [int(line.split(",")[0]) for line in (second / "eval.csv").read_text().splitlines()[1:]]
    assert steps[0] == done and steps == sorted(set(steps)), steps
    assert len(steps) <= 2 + (steps[-1] - done) // 128, steps
    assert cfg["seed"] == 7 and second.name.endswith("_s7")  # not --seed's default 0
    import numba
    import torch

    # the thread counts the result can depend on are recorded
    assert cfg["threads"] == {"torch": torch.get_num_threads(), "numba": numba.get_num_threads()}
    # the cost to train a resumed run is both legs' (the leaderboard's column)
    first_cfg = json.loads((first / "config.json").read_text())
    assert first_cfg["train_wall_total_s"] == first_cfg["train_wall_s"] > 0
    assert cfg["train_wall_total_s"] == pytest.approx(first_cfg["train_wall_s"] + cfg["train_wall_s"], abs=0.11)
    assert train.main(_train_args("ppo", 256, 4, tmp_path / "c", ["--resume", str(first), "--seed", "3"])) == 0
    (third,) = list((tmp_path / "c").iterdir())
    assert json.loads((third / "config.json").read_text())["seed"] == 3  # a given --seed still wins
    # without --n-envs a resume keeps the run's batch (it took the YAML's 64 and made a 16k-step rollout)
    args = _train_args("ppo", 256, 4, tmp_path / "d", ["--resume", str(first)])
    i = args.index("--n-envs")
    del args[i : i + 2]
    assert train.main(args) == 0
    (fourth,) = list((tmp_path / "d").iterdir())
    assert json.loads((fourth / "config.json").read_text())["n_envs"] == first_cfg["n_envs"] == 4
    # and its validation: a resume without the flags validated every 50k steps on 10 scenarios
    # (the defaults) whatever the run had done, and mixed suite sizes in one eval.csv
    from fault_aircraft_env.agents.training import resolve_settings

    def validation(**given):
        cfg = resolve_settings("ppo", resume=str(first), log_dir=tmp_path / "e", **given).config
        return cfg.eval_freq, cfg.eval_scenarios, cfg.select_last

    own = (first_cfg["eval_freq"], first_cfg["eval_scenarios"], first_cfg["select_last"])
    assert validation() == own == (10**9, 1, 0)
    assert validation(eval_freq=128, eval_scenarios=2, select_last=3) == (128, 2, 3)  # given values win
    assert cfg["eval_freq"] == 128
    assert resolve_settings("ppo", log_dir=tmp_path / "e").config.eval_freq == 50_000  # a fresh run's default
    assert not (tmp_path / "e").exists()


@pytest.mark.slow
@pytest.mark.parametrize(("signame", "code"), [("SIGINT", 130), ("SIGTERM", 143)])
def test_ctrl_c_or_sigterm_saves_a_final_checkpoint(tmp_path, signame, code):
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).parents[1]
    proc = subprocess.Popen(
        [sys.executable, str(root / "train.py"), *_train_args("ppo", 100_000_000, 4, tmp_path)],
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,
    )
    # generous limits that only stop a hang: a busy CI machine once took more than two minutes
    # to begin, and a signal sent before learning tests something else
    deadline = time.time() + 600

    def wait(condition, what):
        while not condition():
            if time.time() > deadline or proc.poll() is not None:
                proc.kill()
                err = proc.communicate()[1]
                pytest.fail(f"train.py did not {what} (exit {proc.returncode}): {err}")
            time.sleep(0.2)

    def events():
        return list(tmp_path.glob("*/tb/*/events*"))

    wait(lambda: events(), "begin learning")
    # the file SB3 opens at the start grows when the first rollout is logged: steps were taken
    # (a fixed wait once sent the signal, on a busy machine, before the first step)
    start = events()[0].stat().st_size
    wait(lambda: events()[0].stat().st_size > start, "log its first rollout")
    proc.send_signal(getattr(signal, signame))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == code, err
    (run,) = list(tmp_path.iterdir())
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["interrupted"] is True and cfg["timesteps_done"] > 0
    assert (run / "model.zip").is_file() and (run / "normalization.json").is_file()
    assert "final checkpoint saved" in err


def test_a_signal_that_lands_in_compiled_code_still_saves_a_final_checkpoint(tmp_path, monkeypatch):
    # as seen in a full test run (2026-12-17): SIGTERM's handler ran inside numba's unpickling of a cached
    # trim kernel, and the KeyboardInterrupt came out as "SystemError: CPUDispatcher(...) returned
    # a result with an exception set", which ended train.py with exit 1 and no checkpoint
    from stable_baselines3 import PPO

    from fault_aircraft_env.agents.training import Interrupted, train

    def learn(self, *args, **kwargs):
        self.num_timesteps = 64
        raise SystemError("CPUDispatcher(<function _newton_kernel>) returned a result with an exception set") from (
            KeyboardInterrupt()
        )

    monkeypatch.setattr(PPO, "learn", learn)
    hp = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "policy_kwargs": {"net_arch": [16, 16]}}
    settings = dict(total_timesteps=10_000, seed=0, n_envs=2, env_kwargs={"episode_s": 10.0}, hyperparams=hp)
    settings |= dict(device="cpu", log_dir=str(tmp_path), eval_freq=10**9, eval_scenarios=1)
    with pytest.raises(Interrupted) as info:
        train("ppo", **settings)
    cfg = json.loads((info.value.run_dir / "config.json").read_text())
    assert cfg["interrupted"] is True and (info.value.run_dir / "model.zip").is_file()

    def fails(self, *args, **kwargs):  # any other SystemError is a defect, not an interrupt
        raise SystemError("something else")

    monkeypatch.setattr(PPO, "learn", fails)
    with pytest.raises(SystemError, match="something else"):
        train("ppo", **settings)


@pytest.mark.slow
def test_a_short_off_policy_run_warns_and_still_scores_its_final_model(tmp_path, capsys):
    run = _train(tmp_path, "sac", steps=64, extra=["learning_starts=1000"])
    err = capsys.readouterr().err
    assert "learning_starts = 1000 >= --total-timesteps 64: SAC makes no gradient step" in err
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["warnings"] and "no gradient step" in cfg["warnings"][0]
    rows = (run / "eval.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[-1].startswith("64,")  # header, the untrained row, the final model


def test_an_on_policy_run_says_it_trains_whole_rollouts_and_when_nothing_is_validated(tmp_path):
    """PPO collects n_steps x n_envs a rollout: asked for 20,000 steps it trains 32,768, and says
    so; below --eval-freq only the untrained and the final model are scored."""
    from fault_aircraft_env.agents.training import resolve_settings

    warnings = resolve_settings("ppo", total_timesteps=20_000, log_dir=tmp_path).config.warnings
    assert (
        "rollouts of n_steps x n_envs = 256 x 64 = 16,384 steps: --total-timesteps 20,000 trains 32,768" in warnings[0]
    )
    assert "validation scores the untrained and the final model only" in warnings[1]
    assert resolve_settings("ppo", total_timesteps=16_384 * 4, log_dir=tmp_path).config.warnings == []


@pytest.mark.slow
def test_resume_keeps_the_runs_env_settings_and_refuses_contradictions(tmp_path, capsys):
    first_args = _train_args("ppo", 256, 4, tmp_path / "a", ["--hyperparams", "action_rate_penalty=0.5"])
    # a second --hyperparams adds to the first (the tiny test settings stay)
    assert train_cli.build_parser().parse_args(first_args).hyperparams[-2:] == [NETS["ppo"], "action_rate_penalty=0.5"]
    first_args[first_args.index("--env-kwargs") + 1] = '{"episode_s": 10.0, "action_mode": "absolute"}'
    assert train.main(first_args) == 0
    (first,) = list((tmp_path / "a").iterdir())
    resumed = _train_args("ppo", 256, 4, tmp_path / "b")
    at = resumed.index("--env-kwargs")
    del resumed[at : at + 2]
    assert "--env-kwargs" not in resumed
    assert train.main([*resumed, "--resume", str(first)]) == 0
    (second,) = list((tmp_path / "b").iterdir())
    cfg = json.loads((second / "config.json").read_text())
    assert cfg["env_kwargs"] == {"episode_s": 10.0, "action_mode": "absolute"}
    # and the training-only reward terms it learned from, which the YAML does not hold
    assert cfg["hyperparams"]["action_rate_penalty"] == 0.5 and cfg["hyperparams"]["potential_shaping"] == 0.0
    # the resumed model is still refused where the original is
    assert evaluate.main(["--policy", str(second / "model.zip"), "--episodes", "1", "--no-progress"]) == 2
    assert "trained with action_mode = 'absolute'" in capsys.readouterr().err
    bad = _train_args("ppo", 256, 4, tmp_path / "c", ["--resume", str(first)])
    assert train.main(bad) == 2
    assert "the run was trained with env_kwargs" in capsys.readouterr().err and not (tmp_path / "c").exists()
    bad = [*resumed, "--resume", str(first), "--hyperparams", "action_rate_penalty=0.2"]
    bad[bad.index("--log-dir") + 1] = str(tmp_path / "d")
    assert train.main(bad) == 2
    err = capsys.readouterr().err
    assert "trained with action_rate_penalty = 0.5; --hyperparams action_rate_penalty=0.2" in err
    assert not (tmp_path / "d").exists()


@pytest.mark.slow
def test_an_agent_is_scored_on_a_suite_with_other_flight_conditions(tmp_path):
    run = _train(tmp_path, "ppo")  # trained with delayed detection and realistic actuators
    out = tmp_path / "thesis.json"
    args = ["--policy", str(run / "model.zip"), "--suite", "thesis", "--episodes", "1", "--json", str(out)]
    assert evaluate.main([*args, "--no-progress"]) == 0
    (ep,) = json.loads(out.read_text())["policies"][str(run / "model.zip")]["episodes"]
    diff = ep["policy_notes"]["env_differs_from_training"]
    assert diff["detection"] == {"trained": "delayed", "evaluated": "instant"}
    assert diff["ideal_actuators"] == {"trained": False, "evaluated": True}
    assert diff["episode_s"] == {"trained": 10.0, "evaluated": 110.0}


_RL_ZOO_SMALL = {
    "ppo": ["-n", "2048", "-params", "n_envs:4", "n_steps:256", "batch_size:256", "n_epochs:1"],
    "sac": ["-n", "300", "-params", "learning_starts:100", "batch_size:32"],
}


@pytest.mark.slow
@pytest.mark.parametrize(("algo", "conf"), [("ppo", None), ("ppo", "ppo.yml"), ("sac", "sac.yml")])
def test_rl_zoo3_trains_the_env(tmp_path, algo, conf):
    """The ecosystem's own trainer: rl-baselines3-zoo finds the env through --gym-packages, with
    its default hyperparameters or with ours (our YAML files use rl-zoo's conventions, and keep
    this project's own options, CAPS among them, out of the section rl-zoo3 reads)."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).parents[1]
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", "FaultAircraft-v0"]
    cmd += ["--gym-packages", "fault_aircraft_env", "--log-folder", str(tmp_path), "--eval-freq", "-1"]
    if conf:
        cmd += ["--conf-file", str(root / "agents/hyperparams" / conf)]
    cmd += _RL_ZOO_SMALL[algo]
    out = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    (model,) = tmp_path.glob(f"{algo}/FaultAircraft-v0_1/FaultAircraft-v0.zip")
    assert model.stat().st_size > 0


def test_a_project_option_in_the_yaml_section_rl_zoo3_reads_is_refused(tmp_path, monkeypatch):
    import fault_aircraft_env.agents.training as training

    for algo in ("sac", "ppo"):  # the shipped files: CAPS is read from the project's section
        assert load_hyperparams(algo)["caps"]["temporal"] > 0
    monkeypatch.setattr(training, "HYPERPARAMS_DIR", tmp_path)
    (tmp_path / "ppo.yml").write_text("FaultAircraft-v0:\n  n_steps: 64\n  caps: {temporal: 1}\n")
    with pytest.raises(TrainError, match=r"\['caps'\] in the wrong section: .* belong under train_py_only"):
        load_hyperparams("ppo")
    (tmp_path / "ppo.yml").write_text("FaultAircraft-v0:\n  n_steps: 64\ntrain_py_only:\n  n_epochs: 1\n")
    with pytest.raises(TrainError, match=r"\['n_epochs'\] in the wrong section"):
        load_hyperparams("ppo")
    (tmp_path / "ppo.yml").write_text("FaultAircraft-v0:\n  n_steps: 64\ntrain_py_only:\n  caps: {temporal: 1}\n")
    assert load_hyperparams("ppo") == {"n_steps": 64, "caps": {"temporal": 1}}


def test_the_base_controllers_state_is_what_a_residual_agent_sees():
    """LQR's integrators as fractions of their limits, and its switch at detection."""
    from fault_aircraft_env.baselines import make_policy
    from fault_aircraft_env.env import FaultAircraftEnv

    env = FaultAircraftEnv(detection="instant")
    pol = make_policy("lqr", env)
    obs, _ = env.reset(seed=0, options={"failure": {"type": "engine_out", "engine": 1, "onset_s": 1.0}})
    states = []
    start = True
    for _ in range(60):
        a, _ = pol.predict(obs, episode_start=np.array([start]))
        start = False
        states.append(pol.controller_state()[0].copy())
        obs, *_ = env.step(a)
    states = np.array(states)
    assert states.shape == (60, 4) and np.all(np.abs(states) <= 1.0)
    assert states[:19, 3].max() == 0.0 and states[21:, 3].min() == 1.0  # switched at detection, t = 1 s
    z = pol._z[0] / pol._lim[0]  # the integrators, scaled by the anti-windup limits
    np.testing.assert_allclose(pol.controller_state()[0, :3], z, rtol=1e-6)
    assert np.any(np.abs(states[:, :3]) > 0)


@pytest.mark.slow
def test_the_hard_task_draws_as_the_hard_suite_and_is_recorded(tmp_path):
    from fault_aircraft_env.suites import TASKS
    from fault_aircraft_env.vector_env import FaultAircraftVectorEnv

    args = _train_args("ppo", 256, 4, tmp_path, ["--task", "hard"])
    at = args.index("--env-kwargs")
    del args[at : at + 2]
    assert train.main(args) == 0
    (run,) = list(tmp_path.iterdir())
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["task"] == "hard" and cfg["env_kwargs"] == json.loads(json.dumps(TASKS["hard"]))
    assert cfg["command"].startswith("python train.py --algo ppo --total-timesteps 256")
    # validation flew the hard validation scenarios with their own settings: eval.csv's LQR
    # score is LQR's on the first of them, flown here with nothing overridden
    from fault_aircraft_env.agents.policies import policy_for_spec as make_policy
    from fault_aircraft_env.evaluation import run_suite, score_policy
    from fault_aircraft_env.suites import load_suite

    assert cfg["validation_suite"] == "validation_hard"
    suite = load_suite("validation_hard")
    suite["scenarios"] = suite["scenarios"][:1]
    lqr = score_policy(run_suite(["lqr"], suite, make_policy)["lqr"])["summary"]["score"]
    first = next(csv.DictReader((run / "eval.csv").read_text().splitlines()))
    assert abs(float(first["lqr_score"]) - lqr) < 1e-9
    # what it draws: every turbulence level, combined and partial failures, the wide envelope
    venv = FaultAircraftVectorEnv(200, **TASKS["hard"])
    venv.reset(seed=0)
    t = venv.task
    levels = {t.config.turbulence_levels[k] for k in t.TURB_LEVEL}
    assert levels == {"light", "moderate", "severe"} and t.config.episode_steps == 1800
    combined = [fs for fs in t.failures if len(fs) == 2]
    assert 0.2 < len(combined) / 200 < 0.4
    kinds = {f.kind for fs in t.failures for f in fs}
    assert kinds == {"engine_out", "rudder_jam", "elevator_jam", "aileron_jam", "stabilizer_jam"}
    assert any(f.thrust_remaining > 0 for fs in t.failures for f in fs if f.kind == "engine_out")
    assert t.REF[:, 0].min() < 2500 and t.REF[:, 0].max() > 7000


def test_an_unknown_task_is_refused_naming_the_tasks_and_writing_nothing(tmp_path):
    from fault_aircraft_env.agents.training import resolve_settings

    for task in ("mix", "mixed"):  # the mixed task measured no gain and left (docs/experiments.md)
        with pytest.raises(TrainError, match=rf"--task '{task}': allowed default, hard, damage, frontier$"):
            resolve_settings("ppo", task=task, log_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []


def _default_sigint() -> None:
    """In the child: Ctrl-C's default action, whatever the test runner inherited (a shell
    starts background jobs with SIGINT ignored, and Python keeps an ignored SIGINT)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_loading_refuses_an_agent_whose_error_integrals_meant_something_else(tmp_path):
    """The observation's error integrals are integrals of error / reward scale: an agent
    trained with other altitude, airspeed or heading scales would misread them. Reward
    weights change nothing the agent sees, and are accepted."""
    import types

    from fault_aircraft_env.agents.loading import _check_env
    from fault_aircraft_env.agents.run_config import RunConfig
    from fault_aircraft_env.baselines import PolicyError
    from fault_aircraft_env.env import FaultAircraftEnv

    env = FaultAircraftEnv()
    model = types.SimpleNamespace(observation_space=env.observation_space)
    refused = r"trained with heading_scale_deg = 20\.0, but the evaluation env has .* 10\.0"
    with pytest.raises(PolicyError, match=refused):
        _check_env(tmp_path / "model.zip", RunConfig("ppo", env_kwargs={"heading_scale_deg": 20.0}), model, env)
    _check_env(tmp_path / "model.zip", RunConfig("ppo", env_kwargs={"w_heading": 0.3, "w_altitude": 0.2}), model, env)


def test_pinned_threads_hold_torch_at_one_thread_after_the_threaded_kernel_runs():
    """numba's OpenMP kernel and torch share libgomp, and each threaded kernel launch sets its
    thread count to numba's: with torch alone pinned, torch's ops ran on two OpenMP threads
    again (torch.get_num_threads() still said 1), and one-CPU runs side by side crawled (SAC
    at 24 env steps/s against 268 alone). Pinned, every OpenMP pool stays at one thread,
    and everything is restored afterwards."""
    import numba
    import torch
    from threadpoolctl import threadpool_info

    from fault_aircraft_env.agents.training import pinned_threads
    from fault_aircraft_env.simulate import PARALLEL_MIN_BATCH
    from fault_aircraft_env.vector_env import FaultAircraftVectorEnv

    before = (numba.get_num_threads(), torch.get_num_threads())
    venv = FaultAircraftVectorEnv(PARALLEL_MIN_BATCH)  # large enough for the threaded kernel
    venv.reset(seed=0)
    with pinned_threads(1):
        venv.step(np.zeros((PARALLEL_MIN_BATCH, 6), np.float32))
        assert (numba.get_num_threads(), torch.get_num_threads()) == (1, 1)
        omp = [d["num_threads"] for d in threadpool_info() if d["user_api"] == "openmp"]
        assert omp and all(n == 1 for n in omp), threadpool_info()
    assert (numba.get_num_threads(), torch.get_num_threads()) == before


@pytest.mark.slow
def test_a_saved_n_step_sac_loads_with_its_n_step_buffer_and_no_warning(tmp_path):
    import warnings

    from stable_baselines3 import SAC
    from stable_baselines3.common.buffers import NStepReplayBuffer

    from fault_aircraft_env.agents.archive import load_model

    path = _train(tmp_path, "sac", steps=64) / "model.zip"  # SAC's YAML: 3-step returns
    n = load_hyperparams("sac")["n_steps"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SB3's "n_steps is ignored" would fail here
        model = load_model(SAC, path, device="cpu")
    assert model.replay_buffer_class is NStepReplayBuffer
    assert model.replay_buffer_kwargs == {"n_steps": n, "gamma": model.gamma}
    assert (n, model.gamma) == (3, 0.995)  # as the YAML that trained it


# --- defects found from outside (issue 32) ------------------------------------------------------
def test_resume_of_a_model_without_its_run_config_is_refused(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "model.zip").write_bytes(b"PK")  # refused before it is even opened
    assert _exit_code(_train_args("ppo", 64, 1, tmp_path / "out", ["--resume", str(tmp_path / "run")])) == 2
    assert "no config.json beside model.zip" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--hyperparams", "normalize={clip_obs: -1}"], "normalize clip_obs = -1: allowed is a positive number"),
        (["--hyperparams", "normalize={gamma: 2}"], r"normalize gamma = 2: allowed is a number in \(0, 1\]"),
        (["--hyperparams", "normalize={norm_obs: 3}"], "normalize norm_obs = 3: allowed is true or false"),
        (["--residual-scale", "5"], "--residual-scale 5.0 without --residual"),
        (["--hyperparams", "policy_kwargs={net_arch: [-1]}"], "policy_kwargs = {'net_arch': \\[-1\\]} for PPO"),
        (["--device", "bogus"], "--device 'bogus': allowed are cpu, cuda"),
        (
            ["--env-kwargs", '{"sensor_noise": ' + "9" * 400 + "}"],
            "sensor_noise = 9+\\.\\.\\.9+ \\(400 characters\\) is too large",
        ),
    ],
)
def test_training_settings_are_checked_before_anything_is_made(tmp_path, capsys, extra, message):
    assert _exit_code(_train_args("ppo", 64, 1, tmp_path / "out", extra)) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


def test_a_log_dir_under_a_file_is_refused_before_the_model_is_built(tmp_path, capsys):
    (tmp_path / "afile").write_text("")
    args = _train_args("ppo", 64, 1, tmp_path / "afile" / "runs")
    assert _exit_code(args) == 2
    assert f"{str(tmp_path / 'afile')!r} is a file" in capsys.readouterr().err


def test_a_run_on_pinned_threads_repeats_bit_for_bit(tmp_path):
    """The smoke run's promise (docs/getting_started.md): with --threads 1 the same command
    trains the same weights, and config.json records the thread counts it ran on."""
    import torch

    runs = [_train(tmp_path / name, "ppo", steps=512, extra=["--threads", "1"]) for name in ("a", "b")]
    weights = [_policy_weights(run) for run in runs]
    assert weights[0].keys() == weights[1].keys()
    for key in weights[0]:
        assert torch.equal(weights[0][key], weights[1][key]), key
    for run in runs:
        assert json.loads((run / "config.json").read_text())["threads"] == {"torch": 1, "numba": 1}


def _policy_weights(run):
    import io

    import torch

    with zipfile.ZipFile(run / "model.zip") as zf:
        return torch.load(io.BytesIO(zf.read("policy.pth")), weights_only=True)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--hyperparams", "learning_rate=lin_inf"], "learning_rate = 'lin_inf' for PPO: allowed is a positive number"),
        (["--hyperparams", "learning_rate=" + "1" * 400], r"learning_rate = 1111.*\(400 characters\) for PPO"),
        (["--n-envs", "1000000000"], r"--n-envs 1000000000: allowed is an integer in \[1, 4096\]"),
        (["--env-kwargs", '{"turbulence": {"severe": 1}}'], r"turbulence = \{'severe': 1\}: allowed None"),
        (["--env-kwargs", "[" * 50_000 + "]" * 50_000], "--env-kwargs is nested too deep"),
    ],
)
def test_the_third_attacks_training_inputs_give_one_line_and_leave_nothing(tmp_path, capsys, extra, message):
    args = ["--algo", "ppo", "--total-timesteps", "100", "--log-dir", str(tmp_path / "runs"), *extra]
    assert train.main(args) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "runs").exists()


def test_an_unwritable_log_dir_is_refused_before_anything_is_built(capsys):
    assert train.main(["--algo", "ppo", "--total-timesteps", "100", "--log-dir", "/proc/runs"]) == 2
    err = capsys.readouterr().err
    assert "--log-dir '/proc/runs' cannot be written" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    ("key", "value"), [("correction_loss", 0.01), ("residual_deadband", 0.1), ("scenario_replay", 0.25)]
)
def test_an_option_that_left_the_product_is_refused_by_name_on_and_accepted_off(tmp_path, key, value):
    """Options that measured no gain left the code (docs/experiments.md): set, they are refused
    in one line naming where they went; at their off value (as a resumed config records them)
    they pass."""
    from fault_aircraft_env.agents.training import resolve_settings

    with pytest.raises(TrainError, match=rf"{key} = {value} for PPO: allowed is 0.0 only: the option left the"):
        resolve_settings("ppo", residual="lqr", hyperparams={key: value}, log_dir=tmp_path)
    resolve_settings("ppo", residual="lqr", hyperparams={key: 0.0}, log_dir=tmp_path)


def test_a_run_trained_with_an_option_that_left_the_product_is_refused_at_load(tiny_ppo_runs, tmp_path):
    from fault_aircraft_env.baselines import PolicyError

    run = tmp_path / "run"
    run.mkdir()
    for f in tiny_ppo_runs[0].iterdir():
        if f.is_file():
            (run / f.name).write_bytes(f.read_bytes())
    cfg = json.loads((run / "config.json").read_text())
    cfg["hyperparams"]["residual_gate"] = {"bank_deg": [25, 45]}
    (run / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(PolicyError, match=r"trained with residual_gate = .*an option that left the product") as info:
        load_agent(run / "model.zip")
    assert "\n" not in str(info.value)


def test_train_py_without_the_rl_extra_names_the_install_command_in_one_line(monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "yaml" else real(name, *a))
    assert train.main(["--algo", "sac"]) == 2
    err = capsys.readouterr().err
    assert (
        err
        == "train.py: error: training needs the rl extra (yaml missing): pip install -c constraints.txt -e '.[rl]'\n"
    )
