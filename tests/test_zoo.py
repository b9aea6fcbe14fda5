"""The model zoo: manifest, hashes, the validation choice and ``zoo:NAME`` loading, on a tiny
fixture zoo (tests never load the zoo's own agents); and the shipped manifest's integrity."""

import hashlib
import json
import shutil

import numpy as np
import pytest

from fault_aircraft_env.agents import zoo, zoo_manifest
from fault_aircraft_env.agents.loading import load_agent
from fault_aircraft_env.baselines import PolicyError
from fault_aircraft_env.env import FaultAircraftEnv


@pytest.fixture
def tiny_zoo(tmp_path, tiny_ppo_runs):
    root = tmp_path / "zoo"
    for k, run in enumerate(tiny_ppo_runs):
        shutil.copytree(run, root / "tiny" / f"s{k}", ignore=shutil.ignore_patterns("tb", "best"))
    return root


def test_manifest_hashes_every_file_and_chooses_the_best_validated_seed(tiny_zoo):
    selection = {
        "tiny": {
            "s0": {"suite": "validation", "score": 10.0, "survival": 0.5},
            "s1": {"suite": "validation", "score": 20.0, "survival": 0.4},
        }
    }
    m = zoo.build_manifest(tiny_zoo, {"tiny": "a fixture"}, selection, leaderboard=None)
    entry = m["configs"]["tiny"]
    assert entry["default_seed"] == "s0" and entry["selected_on"] == "validation"  # by survival, then score
    assert entry["algo"] == "ppo" and entry["lib"] == "sb3" and entry["task"] == "default"
    assert set(entry["seeds"]["s0"]["files"]) >= {"model.zip", "config.json", "normalization.json"}
    assert entry["seeds"]["s0"]["files"]["model.zip"] == zoo._sha256(tiny_zoo / "tiny/s0/model.zip")
    cfg = zoo._run_config(tiny_zoo / "tiny/s0")  # the hash is of the runs' shared identity, the sweeps' too
    want = hashlib.sha256(json.dumps(cfg.identity(), sort_keys=True).encode()).hexdigest()[:16]
    assert entry["hyperparams_sha256"] == want and entry["commit"]
    (tiny_zoo / "manifest.json").write_text(json.dumps(m))
    # without a new selection the stored one is kept
    again = zoo.build_manifest(tiny_zoo, {"tiny": "a fixture"}, None, leaderboard=None)
    assert again["configs"]["tiny"]["default_seed"] == "s0"


def test_zoo_name_loads_the_chosen_seed_and_refuses_a_changed_file(tiny_zoo, monkeypatch):
    m = zoo.build_manifest(tiny_zoo, {"tiny": "a fixture"}, leaderboard=None)  # no selection: the first seed
    (tiny_zoo / "manifest.json").write_text(json.dumps(m))
    monkeypatch.setattr(zoo_manifest, "ZOO", tiny_zoo)
    monkeypatch.setattr(zoo.resolve, "__defaults__", (tiny_zoo,))
    assert zoo.resolve("zoo:tiny") == tiny_zoo / "tiny/s0/model.zip"
    assert zoo.resolve("zoo:tiny/s1") == tiny_zoo / "tiny/s1/model.zip"
    env = FaultAircraftEnv(episode_s=5.0)
    agent = load_agent("zoo:tiny/s1", env=env)
    direct = load_agent(tiny_zoo / "tiny/s1/model.zip", env=env)
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(agent.predict(obs)[0], direct.predict(obs)[0])
    with pytest.raises(PolicyError, match="no such configuration; available: tiny"):
        zoo.resolve("zoo:nothing")
    with pytest.raises(PolicyError, match="no such seed"):
        zoo.resolve("zoo:tiny/s9")
    stats = tiny_zoo / "tiny/s0/normalization.json"
    stats.write_text(stats.read_text().replace("1", "2", 1))
    with pytest.raises(PolicyError, match="differs from the manifest's sha256"):
        load_agent("zoo:tiny", env=env)


def test_the_shipped_manifest_matches_the_zoos_files():
    """Every file the manifest names exists with its sha256, every seed folder is in it, and
    the chosen seed is one of its seeds (hashing only: the agents are not loaded)."""
    if not zoo.MANIFEST.is_file():
        pytest.skip("no zoo in this checkout")
    configs = zoo.load_manifest()["configs"]
    assert set(configs) == set(zoo.CONFIGS)
    for name, entry in configs.items():
        assert entry["default_seed"] in entry["seeds"]
        assert {p.name for p in zoo._seeds(zoo.ZOO / name)} == set(entry["seeds"])
        for seed, s in entry["seeds"].items():
            for fname, digest in s["files"].items():
                assert zoo._sha256(zoo.ZOO / name / seed / fname) == digest, (name, seed, fname)


def test_select_reads_earlier_validation_results_and_refuses_other_suites(tiny_zoo, tmp_path, monkeypatch):
    from fault_aircraft_env.suites import load_suite

    monkeypatch.setitem(zoo.CONFIGS, "tiny", "a fixture")
    suite = load_suite("validation")
    n = len(suite["scenarios"])
    doc = {"suite": "validation", "suite_version": suite["version"], "policies": {}}
    for k, score in ((0, 12.5), (1, 30.0)):  # named by path, as evaluate.py names a group's members
        path = f"{tiny_zoo}/tiny/s{k}/model.zip"
        doc["policies"][path] = {"episodes": [{}] * n, "summary": {"score": score, "survival_rate": 0.5 + k / 4}}
    given = tmp_path / "v.json"
    given.write_text(json.dumps(doc))
    sel = zoo.select(tiny_zoo, ["tiny"], results={"tiny": given})
    assert sel == {
        "tiny": {
            "s0": {"suite": "validation", "suite_version": suite["version"], "score": 12.5, "survival": 0.5},
            "s1": {"suite": "validation", "suite_version": suite["version"], "score": 30.0, "survival": 0.75},
        }
    }
    given.write_text(json.dumps(doc | {"suite": "default"}))
    with pytest.raises(PolicyError, match="not validation"):
        zoo.select(tiny_zoo, ["tiny"], results={"tiny": given})
    short = {p: {**v, "episodes": v["episodes"][:3]} for p, v in doc["policies"].items()}
    given.write_text(json.dumps(doc | {"policies": short}))
    with pytest.raises(PolicyError, match="not every policy flew all"):
        zoo.select(tiny_zoo, ["tiny"], results={"tiny": given})


def test_ctrl_c_during_selection_exits_130_and_leaves_the_manifest(tmp_path, monkeypatch, capsys):
    def interrupted(**kwargs):
        raise KeyboardInterrupt

    manifest = tmp_path / "manifest.json"
    manifest.write_text("{}")
    monkeypatch.setattr(zoo, "MANIFEST", manifest)
    monkeypatch.setattr(zoo, "select", interrupted)
    assert zoo.main(["--select", "sac"]) == 130
    assert manifest.read_text() == "{}" and "the manifest was not written" in capsys.readouterr().err


def test_a_refused_selection_exits_2_on_stderr_and_leaves_the_manifest(tmp_path, monkeypatch, capsys):
    def refused(**kwargs):
        raise PolicyError("zoo seed 'x' has no config.json beside its model.zip")

    manifest = tmp_path / "manifest.json"
    manifest.write_text("{}")
    monkeypatch.setattr(zoo, "MANIFEST", manifest)
    monkeypatch.setattr(zoo, "select", refused)
    assert zoo.main(["--select", "sac"]) == 2
    out = capsys.readouterr()
    assert (
        manifest.read_text() == "{}"
        and out.err.startswith("fault_aircraft_env.agents.zoo: error: zoo seed 'x'")
        and not out.out
    )


@pytest.mark.parametrize("name", ["ppo/s3", "sac/s112"])
def test_an_agents_action_does_not_depend_on_how_many_rows_share_its_batch(name):
    """torch's and JAX's CPU kernels for a few rows differ from those for many in the last
    digits, which once made a learned agent's flight depend on how the evaluator chunked the
    suite. Each row's action alone (1-D), in batches of 1-9 rows and in one of 64 must be equal
    to the bit, for a torch (PPO) and a JAX (SBX SAC) agent of the zoo."""
    path = zoo.ZOO / name / "model.zip"
    if not path.is_file():
        pytest.skip("no zoo in this checkout")
    env = FaultAircraftEnv()
    agent = load_agent(path, env=env)
    obs = np.random.default_rng(0).normal(size=(64, env.observation_space.shape[0])).astype(np.float32)
    full, _ = agent.predict(obs)
    for n in range(1, 10):
        part, _ = agent.predict(obs[:n], episode_start=np.zeros(n, dtype=bool))
        np.testing.assert_array_equal(part, full[:n], err_msg=f"{n} rows")
    np.testing.assert_array_equal(agent.predict(obs[5])[0], full[5])


def test_an_installed_package_reads_the_zoo_from_FAE_ZOO_or_says_in_one_line_where_it_is(
    tiny_zoo, tmp_path, monkeypatch
):
    """A wheel ships the manifest, not the models: an empty folder in place of the package's zoo
    names where to get them; FAE_ZOO (or zoo=) points at a checkout's files, checked by sha256."""
    m = zoo.build_manifest(tiny_zoo, {"tiny": "a fixture"}, leaderboard=None)
    (tiny_zoo / "manifest.json").write_text(json.dumps(m))
    installed = tmp_path / "site" / "zoo"
    installed.mkdir(parents=True)
    shutil.copy(tiny_zoo / "manifest.json", installed / "manifest.json")  # what the wheel holds
    monkeypatch.setattr(zoo_manifest, "ZOO", installed)
    monkeypatch.setattr(zoo_manifest, "MANIFEST", installed / "manifest.json")
    monkeypatch.delenv("FAE_ZOO", raising=False)
    with pytest.raises(PolicyError, match=r"not in the wheel: clone it and set FAE_ZOO=CLONE/agents/zoo") as info:
        load_agent("zoo:tiny")
    assert "\n" not in str(info.value)
    assert zoo.resolve("zoo:tiny", zoo=tiny_zoo) == tiny_zoo / "tiny/s0/model.zip"
    monkeypatch.setenv("FAE_ZOO", str(tiny_zoo))
    assert load_agent("zoo:tiny", check_only=True) is None
    (tiny_zoo / "manifest.json").unlink()  # the package's manifest then vouches for the folder's files
    assert zoo.resolve("zoo:tiny/s1") == tiny_zoo / "tiny/s1/model.zip"


def test_a_runs_physics_is_what_it_recorded_else_the_last_change_before_its_package():
    from fault_aircraft_env.physics import PHYSICS_VERSION, physics_of

    assert physics_of("0.6", "0.5.0") == "0.6"  # recorded (0.6 onwards) wins
    assert [physics_of(None, v) for v in ("0.2.0", "0.3.0", "0.4.0", "0.5.0")] == ["0.2", "0.3", "0.4", "0.4"]
    assert physics_of(None, None) is None and physics_of(None, "0.0.9") is None
    manifest = zoo.load_manifest()
    for name, entry in manifest["configs"].items():  # the shipped zoo: learned on older physics, and says so
        assert entry["physics_version"] in ("0.3", "0.4", PHYSICS_VERSION), name
