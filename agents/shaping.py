"""Training-only reward terms: potential-based shaping (Ng, Harada & Russell 1999, "Policy
invariance under reward transformations") and an action-rate penalty.

The env's step reward saturates: each tracking term stops changing once its error passes
its scale (50 m, 5 m/s, 10 deg). After a failure the errors often are past it, and then the
reward says nothing about which way to fly; only the crash, seconds later, does. The
shaping term

    F = gamma * Phi(s') - Phi(s),   Phi(s) = -k * (w_h |h_err| + w_V |V_err| + w_psi |psi_err|)

with the errors in observation units (100 m, 10 m/s, 0.5 rad) and the env's reward weights
rewards every step that reduces an error, however large. Added with the discount the agent
uses, and with potential 0 after a crash, it leaves the optimal policy unchanged: over an
episode it sums to a discounted difference of two potentials.

The potential is that of what the agent observes, sensor noise included (the hard task's
noise adds zero-mean jitter to F, and telescopes away like the rest).

It changes only what the agent learns from. Scores, validation and the logged episode
returns (the VecMonitor inside this wrapper) are the env's own rewards. The coefficient is
the ``potential_shaping`` hyperparameter (0: off), recorded in the run's config.

The env's smoothness term, ``0.1 min(mean |a_t - a_(t-1)| / 0.05, 1)``, saturates at a mean
change of 0.05 per step: a policy whose commands jump by half their range every step (the
shipped SAC's do; the actuators' 40 deg/s rate limits turn that into a dither of about a
degree) pays no more than one that moves them by 5 %. The action-rate penalty

    -c * mean_k |a_t,k - a_(t-1),k|

over the agent's own six outputs (the residual correction, for a residual agent), with
a_(t-1) = 0 before an episode's first action (the env's own term starts from the trim, which
is 0 in the default ``trim_offset`` mode), grows with the chatter however large. It is
not potential-based, so it does change the optimal policy: towards smoother commands. The
coefficient is the ``action_rate_penalty`` hyperparameter (0: off), recorded in the run's
config; like the shaping, it never enters scores, validation or the logged returns.

A residual agent's correction costs nothing in the env's reward until it changes the flight,
and residual PPO (docs/experiments.md) lost elevator jams that its base alone flies. The
residual penalty

    -c * mean_k |a_t,k|

over the agent's six outputs (the correction before its ``--residual-scale``, clipped to
-1..1 as the residual env applies it) is meant to make every correction pay for itself, so
that the agent leaves the base alone where the base flies well, while a crash
(``crash_penalty``, 1200 steps' worth) still outweighs any correction that prevents it. It is
on the action the agent sends, exploration noise included: for a Gaussian policy whose noise
is as large as its mean correction, E|mean + noise| changes far more with the noise than with
the mean, so the penalty likely shrinks the noise more than the correction (docs/experiments.md: with PPO
it did not reach the aim). It is the ``residual_penalty``
hyperparameter (0: off), for residual agents only, recorded in the run's config; it too
never enters scores, validation or the logged returns.

A plain agent's action is, in the env's default ``trim_offset`` mode, each effector's offset
from the episode's initial trim, and the env's reward charges no offset that leaves the
flight as it is. The six effectors are redundant in cruise (elevator against stabilizer, one
throttle against the other with aileron and rudder holding the difference), so SAC learns
cruise configurations far from the trim, and a jam's step is then taken from there: the
seeds that lost small nose-up elevator jams at the load-factor limit had flown the elevator
well trailing-edge down of the trim's deflection, held by a nose-up stabilizer, where the
seeds and classical policies that survived them held it near the trim
(docs/learned_agents.md). The trim-offset penalty

    -c * mean_k |clip(a_t,k, -1, 1)|

(the residual penalty's cost, on a plain agent's action) charges every offset, as an LQR's
control weight does, and is meant to keep the agent at the trim wherever leaving it gains
nothing. (It did not hold SAC's elevator nearer the trim, whose offsets are cheap in action
units, but it made SAC track better: docs/learned_agents.md.) It is the
``trim_offset_penalty`` hyperparameter (0: off), for plain agents in ``trim_offset`` mode,
recorded in the run's config; it never enters scores, validation or the logged returns.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

from fault_aircraft_env.task import O_H_ERR, O_PSI_ERR, O_V_ERR, TaskConfig

__all__ = [
    "ActionRatePenaltyVecEnv",
    "PotentialShapingVecEnv",
    "ResidualPenaltyVecEnv",
    "TrimOffsetPenaltyVecEnv",
    "with_reward_terms",
]


class PotentialShapingVecEnv(VecEnvWrapper):
    """Adds ``gamma * Phi(obs') - Phi(obs)`` to each reward (see the module docstring).

    ``coef`` is k >= 0; ``gamma`` must be the agent's discount. A crash (a termination) is an
    absorbing state of potential 0; at a time limit the last observation's potential
    (``infos[i]["terminal_observation"]``) closes the episode, since SB3 bootstraps from it.
    The next episode starts from its first observation's potential.
    """

    def __init__(self, venv, coef: float, gamma: float, config: TaskConfig):
        if not (np.isfinite(coef) and coef >= 0.0):
            raise ValueError(f"potential_shaping = {coef!r} must be a number >= 0")
        if not (0.0 < gamma <= 1.0):
            raise ValueError(f"gamma = {gamma!r} must be in (0, 1]")
        super().__init__(venv)
        self.coef, self.gamma = float(coef), float(gamma)
        self._idx = np.array([O_H_ERR, O_V_ERR, O_PSI_ERR])
        self._w = np.array([config.w_altitude, config.w_airspeed, config.w_heading])
        self._phi = np.zeros(self.num_envs)

    def potential(self, obs: np.ndarray) -> np.ndarray:
        """Phi of a batch of observations (or of one), shape (n,) (or ())."""
        e = np.abs(np.asarray(obs, dtype=np.float64)[..., self._idx])
        return -self.coef * (e @ self._w)

    def reset(self):
        obs = self.venv.reset()
        self._phi = self.potential(obs)
        return obs

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        phi_next = self.potential(obs)
        after_reset = phi_next.copy()
        for i in np.flatnonzero(dones):
            if infos[i].get("TimeLimit.truncated", False):  # the flight goes on: SB3 bootstraps from here
                phi_next[i] = self.potential(infos[i]["terminal_observation"])
            else:  # a crash is absorbing: potential 0 there keeps the optimal policy the same
                phi_next[i] = 0.0
        shaped = rewards + (self.gamma * phi_next - self._phi).astype(rewards.dtype)
        self._phi = after_reset
        return obs, shaped, dones, infos


class _ActionCostVecEnv(VecEnvWrapper):
    """Subtracts ``coef * cost(a_t)`` from each reward, ``cost`` being a subclass's per-env cost
    of the actions the agent sends; ``coef`` >= 0 is the hyperparameter ``name``."""

    name = ""

    def __init__(self, venv, coef: float):
        if not (np.isfinite(coef) and coef >= 0.0):
            raise ValueError(f"{self.name} = {coef!r} must be a number >= 0")
        super().__init__(venv)
        self.coef = float(coef)
        self._cost = np.zeros(self.num_envs)

    def cost(self, actions: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def episodes_ended(self, dones: np.ndarray) -> None:
        """Called after each step with SB3's ``dones`` (the envs that autoreset)."""

    def reset(self):
        return self.venv.reset()

    def step_async(self, actions: np.ndarray) -> None:
        self._cost = self.cost(np.asarray(actions, dtype=np.float64))
        self.venv.step_async(actions)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self.episodes_ended(np.asarray(dones, dtype=bool))
        return obs, rewards - (self.coef * self._cost).astype(rewards.dtype), dones, infos


class ActionRatePenaltyVecEnv(_ActionCostVecEnv):
    """Subtracts ``coef * mean |a_t - a_(t-1)|`` over the action's channels from each reward
    (see the module docstring). ``a_(t-1)`` is 0 at an episode's first step, also after an
    autoreset (SB3's ``dones``). ``coef`` >= 0."""

    name = "action_rate_penalty"

    def __init__(self, venv, coef: float):
        super().__init__(venv, coef)
        self._prev = np.zeros((self.num_envs, *venv.action_space.shape))

    def reset(self):
        self._prev[:] = 0.0
        return self.venv.reset()

    def cost(self, actions: np.ndarray) -> np.ndarray:
        a = actions.reshape(self._prev.shape)
        rate = np.abs(a - self._prev).reshape(self.num_envs, -1).mean(axis=1)
        self._prev = a.copy()
        return rate

    def episodes_ended(self, dones: np.ndarray) -> None:
        self._prev[dones] = 0.0  # the next action is its episode's first


class ResidualPenaltyVecEnv(_ActionCostVecEnv):
    """Subtracts ``coef * mean |clip(a_t, -1, 1)|`` over the action's channels from each reward
    (see the module docstring). Wrap it around a :class:`agents.residual.ResidualVecEnv`, so
    that the actions it sees are the agent's corrections. ``coef`` >= 0."""

    name = "residual_penalty"

    def cost(self, actions: np.ndarray) -> np.ndarray:
        return np.abs(np.clip(actions, -1.0, 1.0)).reshape(self.num_envs, -1).mean(axis=1)


class TrimOffsetPenaltyVecEnv(ResidualPenaltyVecEnv):
    """The same cost on a plain agent's action, which in the env's ``trim_offset`` mode is
    each effector's offset from the trim the episode started in (see the module docstring).
    ``coef`` >= 0."""

    name = "trim_offset_penalty"


def with_reward_terms(venv, weights: dict[str, float], gamma: float, task: TaskConfig):
    """``venv`` under each training-only reward term whose weight is above 0, in the order of
    ``options._REWARD_TERMS`` (as rl-zoo applies its named wrappers in turn). Wrap them outside
    the VecMonitor, so that the logged returns stay the env's own, and outside the residual
    wrapper, so that ``residual_penalty`` sees the corrections."""
    from .options import _REWARD_TERMS

    made = {
        "potential_shaping": lambda w: PotentialShapingVecEnv(venv, w, gamma, task),
        "action_rate_penalty": lambda w: ActionRatePenaltyVecEnv(venv, w),
        "residual_penalty": lambda w: ResidualPenaltyVecEnv(venv, w),
        "trim_offset_penalty": lambda w: TrimOffsetPenaltyVecEnv(venv, w),
    }
    for key in _REWARD_TERMS:
        if weights.get(key, 0.0) > 0.0:
            venv = made[key](weights[key])
    return venv
