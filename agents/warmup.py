"""Critic warm-up for off-policy agents: the actor waits while the critic learns.

A residual agent starts as its base controller (``agents/residual.py``). From its first
gradient step, though, its actor follows a critic that has not yet seen enough of the base
controller's flights to tell a better correction from a worse one, and the correction
drifts away from zero before it can improve anything (residual SAC on the hard task lost a
quarter of LQR's validation score in its first 100k steps). Silver et al. (2018, "Residual
policy learning") train the critic alone first. ``critic_warmup = N`` does that: for the
first N gradient steps the actor and the entropy coefficient keep their initial values
(their learning rate is 0; their gradients are still computed, and Adam's moment estimates
still run), while the critic learns the values of the policy the run starts from.

Set the initial entropy coefficient with it: the critic's targets carry ``-alpha log pi``,
and with a narrow initial policy and SB3's initial alpha of 1 that term outweighs the
reward (``--hyperparams critic_warmup=50000 ent_coef=auto_0.01``).
"""

from __future__ import annotations

from typing import Any

__all__ = ["with_critic_warmup"]

_CLASSES: dict[type, type] = {}


class _CriticWarmup:
    critic_warmup = 0  # gradient steps with the actor (and SAC/TQC's entropy coefficient) held

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(optimizers)  # type: ignore[misc]
        if self._n_updates >= self.critic_warmup:  # type: ignore[attr-defined]
            return
        held = [self.actor.optimizer, getattr(self, "ent_coef_optimizer", None)]  # type: ignore[attr-defined]
        for opt in optimizers if isinstance(optimizers, list) else [optimizers]:
            if any(opt is h for h in held):
                for group in opt.param_groups:
                    group["lr"] = 0.0


def with_critic_warmup(cls: type) -> type:
    """``cls`` (SAC, TQC, TD3 or DDPG) whose instances hold their actor for ``critic_warmup``
    gradient steps (an instance attribute, saved with the model). Models it saves load with
    ``cls`` itself."""
    if cls not in _CLASSES:
        _CLASSES[cls] = type(cls.__name__, (_CriticWarmup, cls), {"__module__": __name__})
    return _CLASSES[cls]
