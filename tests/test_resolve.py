"""``agents.training.resolve``: a run worked out from its request alone, training nothing
(no clock, no git, no library versions), and ``resolve_settings`` stamping it after."""

import pytest

from fault_aircraft_env.agents import training
from fault_aircraft_env.agents.options import DEFAULT_RESIDUAL_SCALE
from fault_aircraft_env.agents.run_config import RunConfig
from fault_aircraft_env.agents.training import RunRequest, TrainError, resolve, resolve_settings


@pytest.fixture
def no_clock_no_git(monkeypatch):
    """resolve() must not ask the clock or git: both raise here."""

    class _NoClock:
        class datetime:
            @staticmethod
            def now():
                raise AssertionError("resolve() asked the clock")

    def no_git():
        raise AssertionError("resolve() asked git")

    monkeypatch.setattr(training, "dt", _NoClock)
    monkeypatch.setattr(training, "git_commit", no_git)


def test_resolve_is_a_function_of_its_request(no_clock_no_git, tmp_path):
    request = RunRequest("ppo", total_timesteps=256, n_envs=2, log_dir=tmp_path, argv=["--algo", "ppo"])
    a, b = resolve(request), resolve(request)
    assert a.config == b.config and a.model_kwargs.keys() == b.model_kwargs.keys()  # schedules are new callables
    cfg = a.config
    assert a.run_dir is None and cfg.commit is None and cfg.torch_version is None and cfg.threads is None
    assert (cfg.algo, cfg.n_envs, cfg.total_timesteps, cfg.task, cfg.command) == (
        "ppo",
        2,
        256,
        "default",
        "python train.py --algo ppo",
    )
    assert list(tmp_path.iterdir()) == []  # it makes nothing


def test_resolve_takes_the_yaml_under_the_command_line_and_one_default_scale(no_clock_no_git, tmp_path):
    plain = resolve(RunRequest("ppo", total_timesteps=64, log_dir=tmp_path)).config
    given = resolve(RunRequest("ppo", total_timesteps=64, hyperparams={"gamma": 0.9}, log_dir=tmp_path))
    assert given.model_kwargs["gamma"] == 0.9 and given.config.hyperparams["gamma"] == 0.9
    assert plain.hyperparams.get("gamma") != 0.9
    residual = resolve(RunRequest("ppo", total_timesteps=64, residual="lqr", log_dir=tmp_path)).config
    assert (residual.residual, residual.residual_scale) == ("lqr", DEFAULT_RESIDUAL_SCALE)
    with pytest.raises(TrainError, match=r"--residual-scale 0.5 without --residual"):
        resolve(RunRequest("ppo", total_timesteps=64, residual_scale=0.5, log_dir=tmp_path))
    with pytest.raises(TrainError, match=r"--residual-scale 2.0: allowed is a number in \(0, 1\]"):
        resolve(RunRequest("ppo", total_timesteps=64, residual="lqr", residual_scale=2.0, log_dir=tmp_path))


def test_resolve_warns_of_a_rounded_step_count_and_a_validation_past_the_end(no_clock_no_git, tmp_path):
    cfg = resolve(RunRequest("ppo", total_timesteps=1000, n_envs=2, eval_freq=10**6, log_dir=tmp_path)).config
    # ppo.yml's rollouts of 256 steps x 2 envs
    assert any("= 512 steps: --total-timesteps 1,000 trains 1,024" in w for w in cfg.warnings), cfg.warnings
    assert any("--eval-freq 1,000,000 is beyond the run's 1,024 steps" in w for w in cfg.warnings)


def test_resolve_settings_names_the_run_and_stamps_its_provenance(tmp_path):
    setup = resolve_settings("ppo", total_timesteps=256, log_dir=tmp_path, seed=3)
    assert (
        setup.run_dir.parent == tmp_path
        and setup.run_dir.name.startswith("ppo_")
        and setup.run_dir.name.endswith("_s3")
    )
    assert setup.config.torch_version and setup.config.sb3_version and setup.config.threads
    assert setup.config == resolve(RunRequest("ppo", total_timesteps=256, log_dir=tmp_path, seed=3)).config.replace(
        commit=setup.config.commit,
        sb3_version=setup.config.sb3_version,
        torch_version=setup.config.torch_version,
        python=setup.config.python,
        threads=setup.config.threads,
    )


def test_resolve_records_the_users_env_settings_apart_from_the_tasks(no_clock_no_git, tmp_path):
    """config.json keeps the merge as flown and, apart, what was set on top of the task, even a
    value equal to the task's own (a diff against the task could not tell it was given)."""
    from fault_aircraft_env.suites import TASKS

    given = {"sensor_noise": 0.02, "episode_s": TASKS["hard"]["episode_s"]}
    setup = resolve(RunRequest("ppo", total_timesteps=64, task="hard", env_kwargs=given, log_dir=tmp_path))
    cfg = setup.config
    assert cfg.env_overrides == given and cfg.env_kwargs["sensor_noise"] == 0.02
    assert setup.validation_env_kwargs == given  # validation flies its scenarios with these on top
    assert RunConfig.from_json(cfg.to_json()).env_overrides == given


def test_a_residual_spec_checks_itself_where_it_is_made():
    import dataclasses

    from fault_aircraft_env.agents.options import ResidualSpec

    assert ResidualSpec.of(None, 0.3) is None and ResidualSpec.of("lqr", None).scale == DEFAULT_RESIDUAL_SCALE
    assert RunConfig("ppo", residual="lqr").residual_spec == ResidualSpec("lqr", DEFAULT_RESIDUAL_SCALE)
    with pytest.raises(ValueError, match=r"--residual 'pid': choose one of lqr, lqr_soft_stab"):
        ResidualSpec("pid")
    for bad in (0, 1.5, True, "0.5"):
        with pytest.raises(ValueError, match=r"allowed is a number in \(0, 1\]"):
            ResidualSpec("lqr", bad)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ResidualSpec("lqr").scale = 0.5  # type: ignore[misc]
