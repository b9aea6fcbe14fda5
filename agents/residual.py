"""Residual RL on top of a classical controller.

The env sees ``clip(base(obs) + scale * agent(obs), -1, 1)``: the agent learns only a
correction to a safe controller (``lqr`` or ``sdre``). Done naively this makes the
controller worse before it learns anything: exploration noise and a randomly
initialised output layer push the correction away from zero. So:

- the policy's output layer starts at exactly zero (weights and bias), so the
  deterministic correction is 0 and the untrained agent *is* the base controller;
- the exploration noise starts small (``residual_log_std``, default -3: std 0.05 of the
  already small ``scale``), and the YAML files use conservative learning rates.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from stable_baselines3.common.vec_env import VecEnvWrapper

from baselines import make_policy

__all__ = ["ResidualVecEnv", "zero_init_output"]


class ResidualVecEnv(VecEnvWrapper):
    """Adds the agent's scaled action to the base controller's. Wrap it directly around
    the raw env (below VecNormalize), so the base controller reads raw observations."""

    def __init__(self, venv, base: str, scale: float):
        super().__init__(venv)
        if not 0.0 < scale <= 1.0:
            raise ValueError(f"residual scale = {scale!r} must be in (0, 1]")
        self.base_name = base
        self.base = make_policy(base, venv)
        self.scale = float(scale)
        self._obs: np.ndarray | None = None
        self._starts = np.ones(self.num_envs, dtype=bool)

    def reset(self) -> np.ndarray:
        self._obs = self.venv.reset()
        self._starts[:] = True
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        base, _ = self.base.predict(self._obs, episode_start=self._starts)
        self._starts[:] = False
        a = np.clip(base + self.scale * np.clip(np.asarray(actions, dtype=np.float32), -1, 1), -1, 1)
        self.venv.step_async(a.astype(np.float32))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs
        self._starts = dones.copy()
        return obs, rewards, dones, infos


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
