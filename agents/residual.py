"""Residual RL on top of a classical controller.

The env sees ``clip(base(obs) + scale * agent(obs'), -1, 1)``: the agent learns only a
correction to a safe controller (one of ``baselines.RESIDUAL_BASES``), from an observation obs' that adds
what it needs to correct it: the base's action and the base's own state (its integrators,
and whether it has switched to its post-failure design). Done naively this makes the
controller worse before it learns anything: exploration noise and a randomly
initialised output layer push the correction away from zero. So:

- the policy's output layer starts at exactly zero (weights and bias), so the
  deterministic correction is 0 and the untrained agent *is* the base controller;
- the exploration noise starts small (``residual_log_std``, default -3: std 0.05 of the
  already small ``scale``), and the YAML files use conservative learning rates.

:class:`Composition` holds the combination, for the training wrapper and the evaluated policy
alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnvWrapper

from fault_aircraft_env.baselines import make_policy
from fault_aircraft_env.baselines.base import ClassicalPolicy
from fault_aircraft_env.task import OBS_CLIP

__all__ = [
    "RESIDUAL_EXTRA",
    "Composition",
    "ResidualVecEnv",
    "augmented_observation",
    "zero_init_output",
]


RESIDUAL_EXTRA = 6 + ClassicalPolicy.N_CONTROLLER_STATE  # base action, then the base's own state


def augmented_observation(obs: np.ndarray, base_action: np.ndarray, base_state: np.ndarray) -> np.ndarray:
    """What a residual agent sees: the env's observation, the base controller's action for it,
    and the base's state that the observation lacks (``ClassicalPolicy.controller_state``:
    its integrators and whether it has switched to the post-failure design)."""
    return np.concatenate([obs, base_action, base_state], axis=1).astype(np.float32)


class Composition:
    """A residual agent's correction and its base, combined for a batch of envs:
    :meth:`observe` gives what the agent sees (the base acts on the observation first, and the
    agent sees its action), :meth:`act` the env's action for the agent's output,
    ``clip(base(obs) + scale * agent, -1, 1)``."""

    def __init__(self, base, scale: float):
        self.base = base
        self.scale = float(scale)
        self._base_action: np.ndarray | None = None

    def observe(self, obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        starts = np.asarray(starts, dtype=bool).reshape(obs.shape[0])
        self._base_action, _ = self.base.predict(obs, episode_start=starts)
        return augmented_observation(obs, self._base_action, self.base.controller_state())

    def act(self, agent_action: np.ndarray) -> np.ndarray:
        return np.clip(self._base_action + self.scale * agent_action, -1, 1).astype(np.float32)


class ResidualVecEnv(VecEnvWrapper):
    """Combines the agent's scaled action with the base controller (:class:`Composition`).
    Wrap it directly around the raw env (below VecNormalize), so the base controller reads raw
    observations.

    The agent observes :func:`augmented_observation` (``N_OBS + RESIDUAL_EXTRA`` entries). The
    base acts once per step on the raw observation, as it would alone, so an agent whose
    output is zero flies exactly as the base. A finished episode's ``terminal_observation``
    carries the base action and state of the step before (the base is already reset for the
    next episode); SB3 uses it only to bootstrap values at the time limit.
    """

    def __init__(self, venv, base: str, scale: float):
        if not 0.0 < scale <= 1.0:
            raise ValueError(f"residual scale = {scale!r} must be in (0, 1]")
        space = venv.observation_space
        n = space.shape[0] + RESIDUAL_EXTRA
        obs_space = spaces.Box(-OBS_CLIP, OBS_CLIP, (n,), np.float32)
        super().__init__(venv, observation_space=obs_space)
        self.base_name = base
        self.base = make_policy(base, venv)
        self.scale = float(scale)
        self.composition = Composition(self.base, self.scale)
        self._extra: np.ndarray | None = None

    def _observe(self, obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        out = self.composition.observe(obs, starts)
        self._extra = out[:, obs.shape[1] :].copy()
        return out

    def reset(self) -> np.ndarray:
        return self._observe(self.venv.reset(), np.ones(self.num_envs, dtype=bool))

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self.composition.act(actions))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        before = self._extra
        out = self._observe(obs, dones)
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = np.concatenate([infos[i]["terminal_observation"], before[i]])
        return out, rewards, dones, infos


def zero_init_output(model: Any, log_std: float = -3.0) -> None:
    """Zero the policy's output layer (and its target copy) and set a small initial
    exploration std, for SAC, TQC, TD3, DDPG, PPO and A2C."""
    with torch.no_grad():
        policy = model.policy
        actor = getattr(policy, "actor", None)
        if actor is not None and hasattr(actor, "mu"):
            mu = actor.mu
            last = mu if isinstance(mu, torch.nn.Linear) else [m for m in mu if isinstance(m, torch.nn.Linear)][-1]
            last.weight.zero_()
            last.bias.zero_()
            if hasattr(actor, "log_std") and isinstance(actor.log_std, torch.nn.Linear):  # SAC, TQC
                actor.log_std.weight.zero_()
                actor.log_std.bias.fill_(log_std)
            target = getattr(policy, "actor_target", None)
            if target is not None:  # TD3, DDPG
                target.load_state_dict(actor.state_dict())
        elif hasattr(policy, "action_net"):  # PPO, A2C
            policy.action_net.weight.zero_()
            policy.action_net.bias.zero_()
            if isinstance(getattr(policy, "log_std", None), torch.nn.Parameter):
                policy.log_std.fill_(log_std)
        else:
            raise TypeError(f"do not know the output layer of {type(policy).__name__}")
