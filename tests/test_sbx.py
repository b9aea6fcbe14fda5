"""``train.py --lib sbx``: SBX (JAX) runs in the same folders, YAML and evaluate path as SB3's."""

import json

import numpy as np
import pytest
from test_training import _train_args

from fault_aircraft_env.agents import evaluate_cli as evaluate
from fault_aircraft_env.agents import train_cli as train
from fault_aircraft_env.agents.loading import MIN_ROWS, load_agent
from fault_aircraft_env.env import FaultAircraftEnv


def test_sb3_only_options_are_refused_with_sbx_naming_them(tmp_path, capsys):
    # TD3's SBX twin has no CAPS, so the run would silently chatter
    assert train.main(_train_args("td3", 64, 1, tmp_path, ["caps={temporal: 5}", "--lib", "sbx"])) == 2
    err = capsys.readouterr().err
    assert "--lib sbx: caps = {'temporal': 5} exists for SB3 models only" in err and "also for SBX SAC and TQC" in err
    assert err.rstrip().endswith("use --lib sb3, or --hyperparams caps=null")  # the way out names only what was refused
    assert train.main(_train_args("sac", 64, 1, tmp_path, ["caps=null", "--lib", "sbx", "--residual", "lqr"])) == 2
    err = capsys.readouterr().err
    assert "--residual lqr exists for SB3 models only" in err
    assert err.rstrip().endswith("use --lib sb3, or no --residual")
    both = ["caps=null", "critic_warmup=10", "--lib", "sbx", "--residual", "lqr"]
    assert train.main(_train_args("sac", 64, 1, tmp_path, both)) == 2
    err = capsys.readouterr().err
    assert "critic_warmup = 10, --residual lqr exist for SB3 models only" in err
    assert err.rstrip().endswith("use --lib sb3, or --hyperparams critic_warmup=0 and no --residual")
    assert train.main(_train_args("a2c", 64, 4, tmp_path, ["--lib", "sbx"])) == 2
    assert "SBX has no A2C" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # refused before any folder was made


def test_sac_and_tqc_train_with_sbx_unless_told_and_what_sbx_lacks_names_the_way_out(tmp_path, capsys):
    from fault_aircraft_env.agents.training import resolve_settings

    def lib(algo, **kw):
        return resolve_settings(algo, log_dir=tmp_path, **kw).config.lib

    assert [lib(a) for a in ("sac", "tqc", "ppo", "td3", "a2c", "ddpg")] == ["sbx", "sbx", *["sb3"] * 4]
    assert lib("sac", lib="sb3") == "sb3" and lib("td3", lib="sbx") == "sbx"
    # the README's residual SAC needs no --lib: SBX has no residual agents, so SB3 trains it, and says so
    setup = resolve_settings("sac", log_dir=tmp_path, residual="lqr")
    assert setup.config.lib == "sb3" and "SAC trains with SB3 here: SBX has no residual agents" in setup.config.warnings
    assert train.main(_train_args("sac", 64, 1, tmp_path, ["--residual", "lqr", "--lib", "sbx"], lib=None)) == 2
    assert "--lib sbx: --residual lqr exists for SB3 models only" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_an_sbx_run_trains_reloads_evaluates_and_resumes_only_as_sbx(tmp_path, algo, capsys):
    pytest.importorskip("sbx")
    n_envs = 4 if algo == "ppo" else 1
    extra = ["caps=null", "--lib", "sbx"]  # PPO's CAPS exists for SB3 models only; SAC's is tested below
    assert train.main(_train_args(algo, 256, n_envs, tmp_path, extra)) == 0
    (run,) = [p for p in tmp_path.iterdir() if p.name.startswith(algo)]
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["lib"] == "sbx" and cfg["sbx_version"] and cfg["jax_version"] and cfg["timesteps_done"] >= 256

    # the evaluate path loads it as SBX, and its actions are the model's own on the normalised
    # observation, asked for as a batch (agents.loading.MIN_ROWS: a lone row is padded)
    env = FaultAircraftEnv(episode_s=10.0)
    agent = load_agent(run / "model.zip", env=env)
    assert type(agent.model).__module__.startswith("sbx.")
    obs, _ = env.reset(seed=3)
    a, _ = agent.predict(obs)
    rows = np.repeat(agent.normalize(obs.astype(np.float32))[None], MIN_ROWS, axis=0)
    b, _ = agent.model.predict(rows, deterministic=True)
    np.testing.assert_array_equal(a, b[0])
    out = tmp_path / "e.json"
    args = ["--policy", str(run / "model.zip"), "--episodes", "1", "--json", str(out), "--no-progress"]
    assert evaluate.main(args) == 0
    assert len(json.loads(out.read_text())["policies"][str(run / "model.zip")]["episodes"]) == 1

    # a resume keeps the library; asking for the other one is refused, naming both
    capsys.readouterr()
    resume = ["--algo", algo, "--resume", str(run), "--total-timesteps", "64", "--log-dir", str(tmp_path / "r")]
    assert train.main([*resume, "--lib", "sb3", "--no-progress"]) == 2
    assert "is a sbx run; --lib sb3 cannot continue it" in capsys.readouterr().err
    # and it resumes from the safe form of the archive (agents/archive.py), its train states restored
    from fault_aircraft_env.agents.archive import SBX_STATES

    assert SBX_STATES in __import__("zipfile").ZipFile(run / "model.zip").namelist()
    assert train.main([*resume, "--hyperparams", "caps=null", "--no-progress"]) == 0

    # compacted as the zoo's files are, it loads and acts the same to the bit, and is smaller
    from fault_aircraft_env.agents.archive import main as archive_main

    size = (run / "model.zip").stat().st_size
    assert archive_main(["--compact", str(run / "model.zip")]) == 0
    assert (run / "model.zip").stat().st_size < size
    np.testing.assert_array_equal(load_agent(run / "model.zip", env=env).predict(obs)[0], a)


def test_an_sbx_model_is_read_without_unpickling_its_policy_or_anything_else(tmp_path):
    """SBX keeps its weights in the pickled policy: the loader never unpickles it, and builds the
    policy afresh with the weights from their msgpack copy, the same to the bit."""
    import gymnasium as gym
    from test_archive import ZOO, plant

    marker = tmp_path / "PWNED"
    run = ZOO / "sac" / "s112"
    env = gym.make("FaultAircraft-v0")
    obs, _ = env.reset(seed=5)
    want = load_agent(run / "model.zip", env=env).predict(obs)[0]
    for key in ("policy", "_last_obs", "ent_coef_state"):
        model = plant(run, tmp_path / key, marker, key=key)
        np.testing.assert_array_equal(load_agent(model, env=env).predict(obs)[0], want)
    assert not marker.exists()


def _linear_actor_case():
    jnp = pytest.importorskip("jax.numpy")
    import jax

    shapes = ((4, 2), (16, 4), (16, 4), (16, 4))
    keys = jax.random.split(jax.random.PRNGKey(3), len(shapes))
    w, obs, nxt, noise = (jax.random.normal(k, shape) for k, shape in zip(keys, shapes, strict=True))
    return jnp, w, obs, nxt, noise


@pytest.mark.parametrize(("lt", "ls"), [(5.0, 2.5), (5.0, 0.0), (0.0, 2.5)])
def test_sbx_caps_terms_are_the_two_terms_on_a_linear_actor(lt, ls):
    """The JAX CAPS terms against agents/actor.py's, written out for mu(s) = s W:
    LT mean ||(s - s') W|| + LS mean ||S noise W||."""
    jnp, w, obs, nxt, noise = _linear_actor_case()
    from fault_aircraft_env.agents.actor_sbx import caps_terms

    got = caps_terms(lambda s: s @ w, obs, nxt, noise, jnp.array([lt, ls, 0.05]))
    norm = jnp.linalg.norm
    expected = lt * norm((obs - nxt) @ w, axis=1).mean() + ls * norm(0.05 * noise @ w, axis=1).mean()
    assert float(got) == pytest.approx(float(expected), rel=1e-5)


def test_sbx_caps_gradient_is_finite_where_the_commands_coincide():
    """Saturated commands are equal for a state and its successor; the norm's gradient there is
    0 (torch's convention), where JAX's own norm gives NaN and would end the run."""
    jnp, w, obs, _, noise = _linear_actor_case()
    import jax

    from fault_aircraft_env.agents.actor_sbx import caps_terms

    def loss(w):
        return caps_terms(lambda s: jnp.tanh(s @ w), obs, obs, 0.0 * noise, jnp.array([5.0, 2.5, 0.05]))

    assert float(loss(w)) == 0.0
    assert np.array_equal(np.asarray(jax.grad(loss)(w)), np.zeros((4, 2)))


def _sbx_params(algo, caps, steps):
    sbx = pytest.importorskip("sbx")
    import jax

    from fault_aircraft_env.agents.actor import actor_options_class

    base = {"sac": sbx.SAC, "tqc": sbx.TQC}[algo]
    cls = base if caps is None else actor_options_class(base)
    kwargs = {"learning_starts": 64, "gradient_steps": 2, "batch_size": 32, "policy_kwargs": {"net_arch": [16, 16]}}
    model = cls("MlpPolicy", FaultAircraftEnv(episode_s=10.0), seed=3, **kwargs)
    if caps is not None:
        model.caps = caps
    model.learn(steps)
    p = model.policy
    critics = (p.qf_state.params,) if algo == "sac" else (p.qf1_state.params, p.qf2_state.params)
    return [np.asarray(leaf) for leaf in jax.tree.leaves((p.actor_state.params, *critics))]


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "tqc"])
def test_sbx_caps_at_zero_weight_learns_as_sbx_does(algo):
    """The CAPS actor updates re-state SBX's (agents/actor_sbx.py), and the batches carry extra
    columns: at zero weights both must give SBX's parameters, to rounding (XLA compiles the
    longer loss in another order), and at the YAML's weights differ by far more (so that the
    weights reach the update at all)."""
    steps = 70  # 6 calls of 2 gradient steps: long enough to differ, short enough that rounding stays small
    plain = _sbx_params(algo, None, steps)
    zero = _sbx_params(algo, {"temporal": 0.0, "spatial": 0.0}, steps)
    assert max(np.abs(a - b).max() for a, b in zip(plain, zero, strict=True)) < 1e-6
    caps = _sbx_params(algo, {"temporal": 5.0, "spatial": 2.5}, steps)
    assert max(np.abs(a - b).max() for a, b in zip(plain, caps, strict=True)) > 1e-4


@pytest.mark.slow
def test_caps_makes_sbx_sacs_actor_smoother_in_time_and_in_state(tmp_path):
    sbx = pytest.importorskip("sbx")
    from test_training import _train

    fast = ["learning_rate=0.003"]  # moves the tiny actor far enough in 384 gradient steps to tell
    sbx_lib = ["--lib", "sbx"]

    def in_state(run):  # the command's change for a 0.05 step in normalised state, over 512 states
        state = sbx.SAC.load(run / "model.zip", device="cpu").policy.actor_state  # loads as SBX's own SAC
        x = np.random.default_rng(0).standard_normal((512, state.params["params"]["Dense_0"]["kernel"].shape[0]))
        near = x + 0.05 * np.random.default_rng(1).standard_normal(x.shape)
        mu, mu_near = (np.asarray(state.apply_fn(state.params, s.astype(np.float32)).mode()) for s in (x, near))
        return np.linalg.norm(mu - mu_near, axis=1).mean()

    def in_time(run):  # the command's change from one step to the next, flown
        env = FaultAircraftEnv(episode_s=5.0)
        agent, changes = load_agent(run / "model.zip", env=env), []
        for seed in range(2):
            obs, _ = env.reset(seed=seed)
            done, last = False, None
            while not done:
                a, _ = agent.predict(obs)
                if last is not None:
                    changes.append(np.linalg.norm(a - last))
                obs, _, term, trunc, _ = env.step(a)
                last, done = a, term or trunc
        return np.mean(changes)

    # both terms in one run (each term alone is the closed-form test's): SBX compiles per run
    plain = _train(tmp_path / "plain", "sac", extra=[*fast, "caps=null", *sbx_lib])
    smooth = _train(tmp_path / "smooth", "sac", extra=[*fast, "caps={temporal: 1000, spatial: 1000}", *sbx_lib])
    assert in_state(smooth) < 0.5 * in_state(plain) and in_time(smooth) < 0.5 * in_time(plain)
    cfg = json.loads((smooth / "config.json").read_text())
    assert cfg["lib"] == "sbx" and cfg["hyperparams"]["caps"] == {"temporal": 1000, "spatial": 1000}


@pytest.mark.slow
def test_crossq_trains_with_sbx_by_default_and_is_read_safely(tmp_path, capsys):
    """CrossQ exists in SBX only: train.py picks it, the archive keeps its batch-norm train
    states in the safe form, and the evaluator flies it; asked for SB3 it says where it is."""
    from fault_aircraft_env.agents.archive import SBX_STATES

    assert train.main(_train_args("crossq", 256, 2, tmp_path, lib=None)) == 0
    (run,) = [p for p in tmp_path.iterdir() if p.name.startswith("crossq")]
    assert json.loads((run / "config.json").read_text())["lib"] == "sbx"
    assert SBX_STATES in __import__("zipfile").ZipFile(run / "model.zip").namelist()
    env = FaultAircraftEnv(episode_s=5.0)
    agent = load_agent(run / "model.zip", env=env)
    obs, _ = env.reset(seed=1)
    rows = np.repeat(agent.normalize(obs.astype(np.float32))[None], MIN_ROWS, axis=0)
    np.testing.assert_array_equal(agent.predict(obs)[0], agent.model.predict(rows, deterministic=True)[0][0])
    capsys.readouterr()
    assert train.main(_train_args("crossq", 256, 2, tmp_path / "sb3", lib="sb3")) == 2
    assert "crossq exists in SBX only" in capsys.readouterr().err
