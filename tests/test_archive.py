"""A model archive is read without unpickling anything (agents/archive.py): a crafted
``model.zip`` whose pickled entries would run code fires on no loading path, and a file the
safe reader cannot rebuild is refused in one line. SBX's paths are in test_sbx.py."""

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fault_aircraft_env.agents.archive import UnsafeModelError
from fault_aircraft_env.agents.loading import load_agent
from fault_aircraft_env.baselines import PolicyError

ZOO = Path(__file__).parents[1] / "agents" / "zoo"


class _Payload:
    """Unpickled, it creates ``marker``: what an attacker's code would do instead."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def plant(run: Path, dest: Path, marker: Path, key: str = "_last_obs", with_config: bool = True) -> Path:
    """A copy of the run folder ``run`` whose model's pickled ``key`` creates ``marker`` when
    unpickled (a new entry if the model has none); returns the copy's model.zip."""
    dest.mkdir(parents=True, exist_ok=True)
    for f in run.iterdir():
        if f.is_file() and (with_config or f.name != "config.json"):
            shutil.copy(f, dest / f.name)
    model = dest / "model.zip"
    with zipfile.ZipFile(run / "model.zip") as src:
        entries = {n: src.read(n) for n in src.namelist()}
    data = json.loads(entries["data"])
    blob = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
    data[key] = {":type:": "<class 'numpy.ndarray'>", ":serialized:": blob}
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(model, "w") as out:
        for name, raw in entries.items():
            out.writestr(name, raw)
    return model


@pytest.fixture
def planted(tmp_path):
    marker = tmp_path / "PWNED"
    return plant(ZOO / "ppo" / "s0", tmp_path / "run", marker), marker


def test_the_payload_fires_when_unpickled_so_the_other_tests_can_fail(planted):
    model, marker = planted
    from fault_aircraft_env.agents.archive import load_model
    from fault_aircraft_env.agents.loading import algo_class

    with pytest.warns(UserWarning, match="trust-model"):
        load_model(algo_class("ppo"), model, trust=True, device="cpu")
    assert marker.exists()


def test_load_agent_reads_a_planted_model_without_running_it_and_flies_it(planted):
    import gymnasium as gym

    model, marker = planted
    env = gym.make("FaultAircraft-v0")
    policy = load_agent(model, env=env)
    load_agent(model, check_only=True)
    obs, _ = env.reset(seed=3)
    action, _ = policy.predict(obs)
    assert not marker.exists()
    # the same weights as the shipped file: the replaced entry is the last observation, not a weight
    shipped = load_agent(ZOO / "ppo" / "s0" / "model.zip", env=env)
    np.testing.assert_array_equal(action, shipped.predict(obs)[0])


def test_an_entry_that_cannot_be_rebuilt_is_refused_in_one_line(tmp_path):
    marker = tmp_path / "PWNED"
    model = plant(ZOO / "ppo" / "s0", tmp_path / "run", marker, key="evil")
    with pytest.raises(UnsafeModelError, match=r"pickled entry 'evil'.*--trust-model") as info:
        load_agent(model)
    assert "\n" not in str(info.value) and not marker.exists()


def test_a_policy_class_other_than_the_algorithms_own_is_refused(tmp_path):
    marker = tmp_path / "PWNED"
    model = plant(ZOO / "ppo" / "s0", tmp_path / "run", marker, key="policy_class")
    with pytest.raises(UnsafeModelError, match="policy_class"):
        load_agent(model)
    assert not marker.exists()


def test_a_pickle_in_the_weights_is_refused(tmp_path):
    """The ``.pth`` weights are read with ``torch.load(weights_only=True)``, which refuses a pickled object."""
    import torch

    marker = tmp_path / "PWNED"
    model = plant(ZOO / "ppo" / "s0", tmp_path / "run", marker)
    with zipfile.ZipFile(model) as src:
        entries = {n: src.read(n) for n in src.namelist()}
    buf = __import__("io").BytesIO()
    torch.save({"x": _Payload(marker)}, buf)
    entries["pytorch_variables.pth"] = buf.getvalue()
    with zipfile.ZipFile(model, "w") as out:
        for name, raw in entries.items():
            out.writestr(name, raw)
    with pytest.raises(PolicyError, match="could not be loaded"):
        load_agent(model)
    assert not marker.exists()


@pytest.mark.slow
def test_evaluate_py_never_runs_a_planted_model(tmp_path):
    """``--policy PATH``, the ``NAME=GLOB`` form, and ``--algo`` for a model with no config.json."""
    from fault_aircraft_env.agents.evaluate_cli import main

    marker = tmp_path / "PWNED"
    a = plant(ZOO / "ppo" / "s0", tmp_path / "a", marker)
    plant(ZOO / "ppo" / "s1", tmp_path / "b", marker)
    bare = plant(ZOO / "ppo" / "s1", tmp_path / "bare", marker, with_config=False)
    for policy in (str(a), f"mine={tmp_path}/[ab]/model.zip"):
        assert main(["--policy", policy, "--episodes", "1", "--no-progress", "--baseline", ""]) == 0
    # no config.json: the normalization statistics are unknown, so this flies it unnormalised
    assert main(["--policy", str(bare), "--algo", "ppo", "--episodes", "1", "--no-progress"]) == 0
    assert not marker.exists()


def test_train_py_resume_never_runs_a_planted_model(tmp_path, capsys):
    """The check of ``--resume`` reads the model as the resume will: a refused flag after it,
    as before, but the payload never fires."""
    from fault_aircraft_env.agents.train_cli import main

    marker = tmp_path / "PWNED"
    plant(ZOO / "ppo" / "s0", tmp_path / "run", marker)
    assert main(["--algo", "ppo", "--resume", str(tmp_path / "run"), "--task", "hard", "--log-dir", str(tmp_path)]) == 2
    assert "contradicts" in capsys.readouterr().err and not marker.exists()
    evil = plant(ZOO / "ppo" / "s0", tmp_path / "evil", marker, key="evil")
    assert main(["--algo", "ppo", "--resume", str(evil.parent), "--log-dir", str(tmp_path)]) == 2
    assert "pickled entry 'evil'" in capsys.readouterr().err and not marker.exists()
