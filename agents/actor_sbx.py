"""CAPS for SBX's SAC and TQC: the terms of agents/actor.py, in JAX, inside SBX's compiled update.

SBX makes all of a training call's gradient steps in one compiled loop, which hands the
actor's update a batch of states but not the states after them, and CAPS's temporal term needs
both. So each replayed batch carries its next states and the CAPS weights as extra columns of
its observations, ``[s | s' | LT, LS, S]``: the critic's update is given the first block only,
and the actor's update splits the rest off and adds the CAPS terms to the algorithm's actor
loss, so that one Adam step follows their sum, as in SB3. The two actor losses are SBX's own,
with its random keys drawn as it draws them, so that zero weights train as SBX does. The
weights travel as data rather than as constants of the compiled code, so a resumed run that
changes them compiles nothing new.

Models it saves load with ``sbx.SAC`` or ``sbx.TQC`` itself (``caps`` is a plain attribute of
the model).
"""

from __future__ import annotations

from typing import Any

__all__ = ["SbxSacCaps", "SbxTqcCaps", "caps_terms"]

_N_WEIGHTS = 3  # LT, LS, S: the columns after the next states


def caps_terms(mu_fn: Any, obs: Any, next_obs: Any, noise: Any, weights: Any):
    """``LT mean ||mu(s) - mu(s')|| + LS mean ||mu(s) - mu(s + S noise)||`` (agents/actor.py)
    for ``weights = (LT, LS, S)`` and standard normal ``noise`` of ``obs``'s shape, with one
    call of ``mu_fn`` over all the states. Where two commands coincide (both saturated, say)
    the norm's gradient is 0, as torch's is, not NaN."""
    import jax.numpy as jnp
    import optax

    lt, ls, sigma = weights[0], weights[1], weights[2]
    mu, mu_next, mu_near = jnp.split(mu_fn(jnp.concatenate([obs, next_obs, obs + sigma * noise])), 3)

    def mean_norm(d):
        return optax.safe_norm(d, 0.0, axis=1).mean()

    return lt * mean_norm(mu - mu_next) + ls * mean_norm(mu - mu_near)


def _actor_step_with_caps(actor_state, ent_coef_state, q_pi, obs, next_obs, weights, noise_key):
    """One actor step on SBX's loss ``mean(alpha log pi - Q)``, ``Q = q_pi(obs, actions)`` being
    the algorithm's, plus the CAPS terms; the new actor state, SBX's part of the loss and the
    entropy estimate."""
    import jax

    noise = jax.random.normal(jax.random.fold_in(noise_key, 1), obs.shape, obs.dtype)

    def loss(params):
        dist = actor_state.apply_fn(params, obs)
        actions = dist.sample(seed=noise_key)
        log_prob = dist.log_prob(actions).reshape(-1, 1)
        ent_coef = ent_coef_state.apply_fn({"params": ent_coef_state.params})
        own = (ent_coef * log_prob - q_pi(obs, actions)).mean()
        caps = caps_terms(lambda s: actor_state.apply_fn(params, s).mode(), obs, next_obs, noise, weights)
        return own + caps, (own, -log_prob.mean())

    (_, (own, entropy)), grads = jax.value_and_grad(loss, has_aux=True)(actor_state.params)
    return actor_state.apply_gradients(grads=grads), own, entropy


def _update_actor_with_caps(actor_state, qf_state, ent_coef_state, obs, next_obs, weights, key):
    """SBX's SAC actor update (``sbx.SAC.update_actor``: the smaller critic) with the CAPS terms
    in its loss; it returns what that one does, the actor loss being SAC's own part."""
    import jax
    import jax.numpy as jnp

    key, dropout_key, noise_key = jax.random.split(key, 3)  # SBX's keys, so that zero weights train as SBX does

    def q_pi(o, a):
        return jnp.min(qf_state.apply_fn(qf_state.params, o, a, rngs={"dropout": dropout_key}), axis=0)

    actor_state, sac_loss, entropy = _actor_step_with_caps(
        actor_state, ent_coef_state, q_pi, obs, next_obs, weights, noise_key
    )
    return actor_state, qf_state, sac_loss, key, entropy


def _update_tqc_actor_with_caps(actor_state, qf1_state, qf2_state, ent_coef_state, obs, next_obs, weights, key):
    """SBX's TQC actor update (``sbx.TQC.update_actor``: the mean of both critics' quantiles)
    with the CAPS terms in its loss, returning what that one does."""
    import jax
    import jax.numpy as jnp

    key, dropout_key_1, dropout_key_2, noise_key = jax.random.split(key, 4)  # SBX's keys

    def q_pi(o, a):
        q1 = qf1_state.apply_fn(qf1_state.params, o, a, rngs={"dropout": dropout_key_1})
        q2 = qf1_state.apply_fn(qf2_state.params, o, a, rngs={"dropout": dropout_key_2})
        return jnp.concatenate((q1[..., None], q2[..., None]), axis=1).mean(axis=2).mean(axis=1, keepdims=True)

    actor_state, tqc_loss, entropy = _actor_step_with_caps(
        actor_state, ent_coef_state, q_pi, obs, next_obs, weights, noise_key
    )
    return actor_state, (qf1_state, qf2_state), tqc_loss, key, entropy


def _split_caps_columns(observations):
    """``[s | s' | LT, LS, S]`` -> ``s, s', (LT, LS, S)`` (the module docstring)."""
    n = (observations.shape[1] - _N_WEIGHTS) // 2
    return observations[:, :n], observations[:, n : 2 * n], observations[0, 2 * n :]


class _SbxCaps:
    """What SBX's SAC and TQC mix-ins share: the replay batches with the CAPS columns."""

    caps: dict[str, float] | None = None  # CAPS weights (agents/actor.py)

    def train(self, gradient_steps: int, batch_size: int) -> None:
        self._carry_caps_columns()
        super().train(gradient_steps, batch_size)  # type: ignore[misc]

    def _carry_caps_columns(self) -> None:
        """Wrap the replay buffer's ``sample`` (once: a loaded model has a new buffer) so that
        its observations carry the next states and the weights (the module docstring)."""
        import torch

        buffer = self.replay_buffer  # type: ignore[attr-defined]
        if getattr(buffer, "_caps_columns", False):
            return
        sample = buffer.sample

        def sample_with_caps_columns(*args, **kwargs):
            out = sample(*args, **kwargs)
            caps = self.caps or {}
            weights = [float(caps.get(k, off)) for k, off in (("temporal", 0.0), ("spatial", 0.0), ("sigma", 0.05))]
            w = torch.tensor(weights, dtype=out.observations.dtype).expand(len(out.observations), _N_WEIGHTS)
            return out._replace(observations=torch.cat([out.observations, out.next_observations, w], dim=1))

        buffer.sample, buffer._caps_columns = sample_with_caps_columns, True


class SbxSacCaps(_SbxCaps):
    """The mix-in that gives SBX's SAC ``caps`` (``agents.actor.actor_options_class`` makes the
    class)."""

    @classmethod
    def update_critic(cls, actor_state, qf_state, ent_coef_state, observations, actions, next_observations, *rest):
        own = observations[:, : next_observations.shape[1]]
        return super().update_critic(actor_state, qf_state, ent_coef_state, own, actions, next_observations, *rest)  # type: ignore[misc]

    @classmethod
    def update_actor_and_temperature(cls, actor_state, qf_state, ent_coef_state, observations, target_entropy, key):
        obs, next_obs, weights = _split_caps_columns(observations)
        actor_state, qf_state, actor_loss, key, entropy = _update_actor_with_caps(
            actor_state, qf_state, ent_coef_state, obs, next_obs, weights, key
        )
        ent_coef_state, ent_coef_loss = cls.update_temperature(target_entropy, ent_coef_state, entropy)  # type: ignore[attr-defined]
        return actor_state, qf_state, ent_coef_state, actor_loss, ent_coef_loss, key


class SbxTqcCaps(_SbxCaps):
    """The mix-in that gives SBX's TQC ``caps``; its critics' update is TQC's own, given the
    first block of the observations."""

    @classmethod
    def update_critic(
        cls,
        n_target_quantiles,
        actor_state,
        qf1_state,
        qf2_state,
        ent_coef_state,
        observations,
        actions,
        next_observations,
        *rest,
    ):
        own = observations[:, : next_observations.shape[1]]
        states = (actor_state, qf1_state, qf2_state, ent_coef_state)
        return super().update_critic(n_target_quantiles, *states, own, actions, next_observations, *rest)  # type: ignore[misc]

    @classmethod
    def update_actor_and_temperature(
        cls, actor_state, qf1_state, qf2_state, ent_coef_state, observations, target_entropy, key
    ):
        obs, next_obs, weights = _split_caps_columns(observations)
        actor_state, qf_states, actor_loss, key, entropy = _update_tqc_actor_with_caps(
            actor_state, qf1_state, qf2_state, ent_coef_state, obs, next_obs, weights, key
        )
        ent_coef_state, ent_coef_loss = cls.update_temperature(target_entropy, ent_coef_state, entropy)  # type: ignore[attr-defined]
        return actor_state, qf_states, ent_coef_state, actor_loss, ent_coef_loss, key
