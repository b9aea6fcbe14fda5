"""The actors' training-only options (agents/actor.py): critic warm-up and CAPS."""

import json
import zipfile

import numpy as np
import pytest
from test_training import _train


@pytest.mark.slow
def test_critic_warmup_holds_the_actor_and_entropy_coefficient_while_the_critic_learns(tmp_path):
    import torch
    from stable_baselines3 import SAC

    from fault_aircraft_env.agents.archive import load_model

    def nets(run):
        model = load_model(SAC, run / "model.zip", device="cpu")
        return model.actor.state_dict(), model.critic.state_dict(), model.log_ent_coef.item()

    start = nets(_train(tmp_path / "start", "sac", steps=64))  # learning_starts 64: not one gradient step
    held_run = _train(tmp_path / "held", "sac", extra=["critic_warmup=100000"])  # 384 gradient steps, all held
    held, moved = nets(held_run), nets(_train(tmp_path / "moved", "sac", extra=["critic_warmup=100"]))

    def same(a, b):
        return all(torch.equal(a[k], b[k]) for k in a)

    assert same(held[0], start[0]) and held[2] == start[2]  # the actor and alpha exactly as initialised
    assert not same(held[1], start[1])  # while the critic learned
    assert not same(moved[0], start[0]) and moved[2] != start[2]  # after 100 steps both move
    cfg = json.loads((held_run / "config.json").read_text())
    assert cfg["hyperparams"]["critic_warmup"] == 100000


def _roughness(command, n_obs):
    """The mean change of ``command`` for a 0.05 step in normalised state, over 512 states."""
    import torch

    gen = torch.Generator().manual_seed(0)
    x = torch.randn(512, n_obs, generator=gen)
    near = x + 0.05 * torch.randn(x.shape, generator=gen)
    with torch.no_grad():
        return (command(x) - command(near)).norm(dim=1).mean().item()


@pytest.mark.slow
def test_caps_makes_the_actor_smoother_in_time_and_in_state(tmp_path):
    from stable_baselines3 import SAC

    from fault_aircraft_env.agents.archive import load_model

    fast = ["learning_rate=0.003"]  # moves the tiny actor far enough in 384 gradient steps to tell

    def roughness(run):
        actor = load_model(SAC, run / "model.zip", device="cpu").actor
        return _roughness(lambda s: actor(s, deterministic=True), actor.observation_space.shape[0])

    plain = roughness(_train(tmp_path / "plain", "sac", extra=[*fast, "caps=null"]))  # the YAML's CAPS off
    spatial = roughness(_train(tmp_path / "spatial", "sac", extra=[*fast, "caps={spatial: 1000, sigma: 0.05}"]))
    temporal_run = _train(tmp_path / "temporal", "sac", extra=[*fast, "caps={temporal: 1000}"])
    temporal = roughness(temporal_run)
    assert spatial < 0.2 * plain and temporal < 0.2 * plain
    cfg = json.loads((temporal_run / "config.json").read_text())
    assert cfg["hyperparams"]["caps"] == {"temporal": 1000}


@pytest.mark.slow
def test_caps_makes_ppos_mean_command_smoother_and_the_model_loads_as_ppo(tmp_path):
    from stable_baselines3 import PPO

    from fault_aircraft_env.agents.archive import load_model

    fast = ["learning_rate=0.003", "n_epochs=4"]

    def roughness(run):
        policy = load_model(PPO, run / "model.zip", device="cpu").policy
        return _roughness(lambda s: policy.get_distribution(s).mode().clamp(-1, 1), policy.observation_space.shape[0])

    plain = roughness(_train(tmp_path / "plain", "ppo", steps=512, extra=[*fast, "caps=null"]))  # the YAML's CAPS off
    smooth_run = _train(tmp_path / "smooth", "ppo", steps=512, extra=[*fast, "caps={temporal: 100, spatial: 100}"])
    assert roughness(smooth_run) < 0.5 * plain
    with zipfile.ZipFile(smooth_run / "model.zip") as saved:  # the model, not the rollout CAPS drew from
        assert "_caps_pairs" not in json.loads(saved.read("data"))
    cfg = json.loads((smooth_run / "config.json").read_text())
    assert cfg["hyperparams"]["caps"] == {"temporal": 100, "spatial": 100}


def test_ppos_caps_pairs_are_successive_states_of_one_env_never_across_a_reset():
    from types import SimpleNamespace

    from fault_aircraft_env.agents.actor import _PolicyOptions

    n_steps, n_envs = 4, 2
    obs = np.arange(n_steps * n_envs, dtype=np.float32).reshape(n_steps, n_envs, 1)  # value = 2 t + env
    starts = np.zeros((n_steps, n_envs), dtype=np.float32)
    starts[2, 1] = 1.0  # env 1 was reset before step 2: (t=1, t=2) is not a pair
    fake = SimpleNamespace(rollout_buffer=SimpleNamespace(observations=obs, episode_starts=starts), device="cpu")
    states, following = _PolicyOptions._consecutive_states(fake)
    pairs = sorted(zip(states[:, 0].tolist(), following[:, 0].tolist(), strict=True))
    assert pairs == [(0, 2), (1, 3), (2, 4), (4, 6), (5, 7)]


@pytest.mark.parametrize(("lt", "ls"), [(5.0, 2.5), (5.0, 0.0), (0.0, 2.5)])
def test_caps_loss_is_its_two_terms_on_a_linear_actor(lt, ls):
    """CAPS's loss (one forward pass over all its states) against the module docstring's terms,
    written out for mu(s) = s W: LT mean ||(s - s') W|| + LS mean ||(s - s~) W||; and the
    commands it returns are mu(s)."""
    from types import SimpleNamespace

    import torch

    from fault_aircraft_env.agents.actor import _caps_loss

    g = torch.Generator().manual_seed(3)
    w, obs, nxt = (torch.randn(*shape, generator=g) for shape in ((4, 2), (16, 4), (16, 4)))
    model = SimpleNamespace(caps={"temporal": lt, "spatial": ls, "sigma": 0.05})
    torch.manual_seed(0)
    loss, mu = _caps_loss(model, lambda s: s @ w, obs, nxt)
    torch.manual_seed(0)
    noisy = obs + 0.05 * torch.randn_like(obs)
    expected = lt * ((obs - nxt) @ w).norm(dim=1).mean() + ls * ((obs - noisy) @ w).norm(dim=1).mean()
    assert float(loss) == pytest.approx(float(expected), rel=1e-6)
    assert torch.allclose(mu, obs @ w, rtol=1e-6, atol=1e-6)
