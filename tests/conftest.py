import os
from pathlib import Path

import pytest

from fault_aircraft_env.params import default_params
from fault_aircraft_env.runners import _pin_blas
from fault_aircraft_env.trim import trim_normal

# JAX compiles every SBX model's updates afresh, though the tests' models share a few shapes:
# its persistent cache, keyed by the computation and JAX's version, compiles each shape once.
# Set before any test imports JAX; train.py's subprocesses inherit it.
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(Path(__file__).parents[1] / ".pytest_cache" / "jax"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
# CI runs two test processes on two cores (pytest -n 2): torch's and BLAS's own thread pools of
# two each would oversubscribe them, for tiny networks and matrices that gain nothing from them.
# The variable reaches torch and the subprocesses; numpy's BLAS is loaded before this file (by
# pytest's plugins), so it is limited as the evaluation workers limit theirs.
os.environ.setdefault("OMP_NUM_THREADS", "1")
_pin_blas()


def pytest_collection_modifyitems(items):
    """SBX's tests last: they start JAX's threads in this process, and a later test's fork
    beside them could deadlock (os.fork warns so). The sort is stable: each part keeps its order.
    With pytest-xdist's default ``--dist load`` each process is sent tests in this order, so
    one that has run an SBX test is sent only SBX tests after it."""
    items.sort(key=lambda item: item.path.name == "test_sbx.py")


@pytest.fixture(scope="session")
def params():
    return default_params()


@pytest.fixture(scope="session")
def normal_trim(params):
    return trim_normal(params)


def _tiny_runs(root, algo, seeds, extra=()):
    """Train tiny runs of ``algo`` under ``root`` (a fixture model, not the zoo's agents)."""
    from fault_aircraft_env.agents import train_cli as train

    for seed in seeds:
        args = ["--algo", algo, "--total-timesteps", "128", "--log-dir", str(root), "--seed", str(seed)]
        args += ["--eval-freq", str(10**9), "--eval-scenarios", "1", "--select-last", "0", "--no-progress"]
        args += ["--hyperparams", *extra]
        assert train.main(args) == 0
    return sorted(root.iterdir())


@pytest.fixture(scope="session")
def tiny_ppo_runs(tmp_path_factory):
    """Two seeds of a tiny PPO (two envs, 8x8 networks, 128 steps)."""
    root = tmp_path_factory.mktemp("tiny_ppo")
    extra = ["n_envs=2", "n_steps=64", "batch_size=64", "n_epochs=1", "policy_kwargs={net_arch: [8, 8]}"]
    return _tiny_runs(root, "ppo", (0, 1), extra)
