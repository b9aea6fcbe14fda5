"""What an off-policy actor learns from, and when: critic warm-up and CAPS smoothness.

Both are options of SAC, TQC, TD3 and DDPG runs (``--hyperparams``), off by default, and
live in a subclass of the SB3 algorithm (:func:`actor_options_class`) whose saved models
load with the algorithm itself.

**Critic warm-up** (``critic_warmup = N``). A residual agent starts as its base controller
(``agents/residual.py``). From its first gradient step, though, its actor follows a critic
that has not yet seen enough of the base controller's flights to tell a better correction
from a worse one, and the correction drifts away from zero before it can improve anything
(residual SAC on the hard task at scale 1.0 fell from LQR's validation score of 43.2 to
9.6-35.9 in its first 100k steps). Silver et al. (2018, "Residual policy learning") train the critic alone first. For
the first N gradient steps the actor and the entropy coefficient keep their initial values
(their learning rate is 0; their gradients are still computed and Adam's moment estimates
still run) while the critic learns the values of the policy the run starts from. Set the
initial entropy coefficient with it: the critic's targets carry ``-alpha log pi``, and with a
narrow initial policy and SB3's initial alpha of 1 that term outweighs the reward
(``--hyperparams critic_warmup=50000 ent_coef=auto_0.01``).

**CAPS** (``caps = {temporal: LT, spatial: LS, sigma: S}``; Mysore et al. 2021, "Regularizing
action policies for smooth control with reinforcement learning"). The learned policies fly
by chattering (docs/experiments.md, Smooth commands): their commands jump by half their range from one
step to the next. CAPS adds to the actor's loss ``LT * mean ||mu(s) - mu(s')||`` (the
deterministic actions of a replayed state and the state after it; Euclidean norms) and
``LS * mean ||mu(s) - mu(s~)||`` with ``s~ ~ N(s, S^2)`` in the normalised observation's units: nearby states, and
the next state, should get nearby commands. With n-step returns (``n_steps`` > 1) the replay
buffer's next state lies n steps on, so the temporal term compares commands n steps apart.
"""

from __future__ import annotations

from typing import Any

__all__ = ["CAPS_KEYS", "actor_options_class"]

_CLASSES: dict[type, type] = {}
CAPS_KEYS = ("temporal", "spatial", "sigma")  # what ``caps`` may set (checked in agents/training.py)


class _ActorOptions:
    critic_warmup = 0  # gradient steps with the actor (and SAC/TQC's entropy coefficient) held
    caps: dict[str, float] | None = None  # CAPS weights, see the module docstring

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(optimizers)  # type: ignore[misc]
        if self._n_updates >= self.critic_warmup:  # type: ignore[attr-defined]
            return
        held = [self.actor.optimizer, getattr(self, "ent_coef_optimizer", None)]  # type: ignore[attr-defined]
        for opt in optimizers if isinstance(optimizers, list) else [optimizers]:
            if any(opt is h for h in held):
                for group in opt.param_groups:
                    group["lr"] = 0.0

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        if self.caps and (self.caps.get("temporal", 0.0) > 0 or self.caps.get("spatial", 0.0) > 0):
            self._install_caps()
        super().train(gradient_steps, batch_size)  # type: ignore[misc]

    def _install_caps(self) -> None:
        """Add the CAPS terms' gradients to the actor's just before each of its optimizer steps:
        SB3's ``train`` samples a batch, computes the actor loss and calls ``backward`` and
        ``step``; the batch is the one the buffer last gave out. The buffer and the optimizer
        are each wrapped once (a loaded model has new ones)."""
        import torch

        buffer, opt = self.replay_buffer, self.actor.optimizer  # type: ignore[attr-defined]
        if not getattr(buffer, "_caps_wrapped", False):
            sample = buffer.sample

            def sample_and_keep(*args, **kwargs):
                buffer._caps_last = out = sample(*args, **kwargs)
                return out

            buffer.sample, buffer._caps_wrapped = sample_and_keep, True
        if getattr(opt, "_caps_wrapped", False):
            return
        step = opt.step

        def deterministic(obs):  # SAC's and TQC's actors sample unless told not to; TD3's never do
            actor = self.actor  # type: ignore[attr-defined]
            return actor(obs, deterministic=True) if hasattr(actor, "action_dist") else actor(obs)

        def step_with_caps(*args, **kwargs):
            batch = getattr(self.replay_buffer, "_caps_last", None)  # type: ignore[attr-defined]
            if batch is not None:
                lt, ls = float(self.caps.get("temporal", 0.0)), float(self.caps.get("spatial", 0.0))
                sigma = float(self.caps.get("sigma", 0.05))
                obs = batch.observations
                mu = deterministic(obs)
                loss = torch.zeros((), device=mu.device)
                if lt > 0:
                    loss = loss + lt * (mu - deterministic(batch.next_observations)).norm(dim=1).mean()
                if ls > 0:
                    loss = loss + ls * (mu - deterministic(obs + sigma * torch.randn_like(obs))).norm(dim=1).mean()
                loss.backward()  # adds to the actor loss's gradients, which SB3 has just computed
                self.logger.record("train/caps_loss", loss.item())  # type: ignore[attr-defined]
            return step(*args, **kwargs)

        opt.step, opt._caps_wrapped = step_with_caps, True


def actor_options_class(cls: type) -> type:
    """``cls`` (SAC, TQC, TD3 or DDPG) whose instances take ``critic_warmup`` and ``caps``
    (instance attributes, saved with the model). Models it saves load with ``cls`` itself."""
    if cls not in _CLASSES:
        _CLASSES[cls] = type(cls.__name__, (_ActorOptions, cls), {"__module__": __name__})
    return _CLASSES[cls]
