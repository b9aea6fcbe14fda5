"""What an actor learns from, and when: critic warm-up and CAPS smoothness.

Critic warm-up is an option of SAC, TQC, TD3 and DDPG runs, CAPS of those and of PPO and A2C
(``--hyperparams``); both live in a subclass of the SB3 algorithm
(:func:`actor_options_class`) whose saved models load with the algorithm itself. SBX's SAC
takes CAPS too, in JAX (``agents/actor_sbx.py``).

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

In PPO and A2C the terms act on the policy's mean command (clipped to the action space, as it
is flown) and join the loss of each minibatch: the pairs of states are drawn from the rollout
just collected (a state and the next one of the same env, never across a reset), as many as
the minibatch holds. Their gradients are added to the minibatch's after SB3 has clipped it,
and the sum is clipped again to ``max_grad_norm``, so that the step's size stays bounded. The
PPO loss is one of normalised advantages, orders of magnitude below SAC's action values, so
its weights are of another scale (agents/hyperparams/ppo.yml).
"""

from __future__ import annotations

from typing import Any

__all__ = ["CAPS_KEYS", "actor_options_class"]

_CLASSES: dict[type, type] = {}
CAPS_KEYS = ("temporal", "spatial", "sigma")  # what ``caps`` may set (checked in agents/training.py)


def _caps_on(caps: dict[str, float] | None) -> bool:
    return bool(caps) and (caps.get("temporal", 0.0) > 0 or caps.get("spatial", 0.0) > 0)  # type: ignore[union-attr]


def _caps_loss(model: Any, deterministic: Any, obs: Any, next_obs: Any):
    """CAPS's loss for a batch of states and the states after them (the module docstring), and
    the commands for ``obs``, which the caller may use again."""
    import torch

    lt, ls = float(model.caps.get("temporal", 0.0)), float(model.caps.get("spatial", 0.0))
    sigma = float(model.caps.get("sigma", 0.05))
    weights, inputs = [], [obs]
    if lt > 0:
        weights.append(lt)
        inputs.append(next_obs)
    if ls > 0:
        weights.append(ls)
        inputs.append(obs + sigma * torch.randn_like(obs))
    # one forward pass over all the states the terms need: at these sizes a pass costs the
    # actor's Python overhead more than its arithmetic
    mu, *others = deterministic(torch.cat(inputs)).split(len(obs))
    loss = sum(
        (w * (mu - other).norm(dim=1).mean() for w, other in zip(weights, others, strict=True)),
        torch.zeros((), device=mu.device),
    )
    return loss, mu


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
        if _caps_on(self.caps):
            self._install_caps()
        super().train(gradient_steps, batch_size)  # type: ignore[misc]

    def _install_caps(self) -> None:
        """Add the CAPS terms' gradients to the actor's just before each of its optimizer steps:
        SB3's ``train`` samples a batch, computes the actor loss and calls ``backward`` and
        ``step``; the batch is the one the buffer last gave out. The buffer and the optimizer
        are each wrapped once (a loaded model has new ones)."""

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
                loss, _ = _caps_loss(self, deterministic, batch.observations, batch.next_observations)
                loss.backward()  # adds to the actor loss's gradients, which SB3 has just computed
                self.logger.record("train/caps_loss", loss.item())  # type: ignore[attr-defined]
            return step(*args, **kwargs)

        opt.step, opt._caps_wrapped = step_with_caps, True


class _PolicyOptions:
    caps: dict[str, float] | None = None  # CAPS weights, see the module docstring

    def train(self) -> None:
        if _caps_on(self.caps):
            self._caps_pairs = self._consecutive_states()
            self._install_loss_terms()
        super().train()  # type: ignore[misc]

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_caps_pairs"]  # type: ignore[misc]  # a rollout's states, not the model

    def _consecutive_states(self):
        """The rollout's states that have a successor in it, and those successors (same env, no
        reset between), as tensors; read before SB3 flattens the buffer."""
        import torch

        buf = self.rollout_buffer  # type: ignore[attr-defined]
        obs, starts = buf.observations, buf.episode_starts  # (n_steps, n_envs, ...), (n_steps, n_envs)
        linked = starts[1:] == 0
        device = self.device  # type: ignore[attr-defined]
        return tuple(torch.as_tensor(x[linked], dtype=torch.float32, device=device) for x in (obs[:-1], obs[1:]))

    def _install_loss_terms(self) -> None:
        """Add the CAPS terms' gradients to each minibatch's just
        before its optimizer step (SB3 has computed and clipped them), clip again, and step.
        Wrapped once per optimizer (a loaded model has a new one)."""
        import torch

        opt = self.policy.optimizer  # type: ignore[attr-defined]
        if getattr(opt, "_caps_wrapped", False):
            return
        step = opt.step
        space = self.action_space  # type: ignore[attr-defined]
        low, high = (torch.as_tensor(b, dtype=torch.float32, device=self.device) for b in (space.low, space.high))  # type: ignore[attr-defined]

        def mean_command(obs):
            return self.policy.get_distribution(obs).mode().clamp(low, high)  # type: ignore[attr-defined]

        def step_with_terms(*args, **kwargs):
            states, following = self._caps_pairs
            if len(states):
                n = min(len(states), int(getattr(self, "batch_size", None) or len(states)))
                pick = torch.randint(len(states), (n,), device=states.device)
                loss, _ = _caps_loss(self, mean_command, states[pick], following[pick])
                loss.backward()
                if self.max_grad_norm:  # type: ignore[attr-defined]
                    torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)  # type: ignore[attr-defined]
                self.logger.record("train/caps_loss", loss.item())  # type: ignore[attr-defined]
            return step(*args, **kwargs)

        opt.step, opt._caps_wrapped = step_with_terms, True


def actor_options_class(cls: type) -> type:
    """``cls`` whose instances take the options above (instance attributes, saved with the
    model): ``critic_warmup`` and ``caps`` for SAC, TQC, TD3 and DDPG, ``caps`` for PPO and A2C and for
    SBX's SAC and TQC. Models it saves load
    with ``cls`` itself."""
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    if cls not in _CLASSES:
        if cls.__module__.startswith("sbx."):  # CAPS only, in JAX (agents/actor_sbx.py)
            import sbx

            from .actor_sbx import SbxSacCaps, SbxTqcCaps

            sbx_options = {sbx.SAC: SbxSacCaps, sbx.TQC: SbxTqcCaps}
            if cls not in sbx_options:  # the other SBX algorithms' compiled updates differ
                raise TypeError(f"CAPS exists for SBX's SAC and TQC only, not {cls.__name__}")
            options: type = sbx_options[cls]
        else:
            options = _PolicyOptions if issubclass(cls, OnPolicyAlgorithm) else _ActorOptions
        _CLASSES[cls] = type(cls.__name__, (options, cls), {"__module__": __name__})
    return _CLASSES[cls]
