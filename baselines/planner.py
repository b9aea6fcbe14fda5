"""``planner``: a privileged sampling-based planner, the benchmark's ceiling.

It is model-predictive path-integral control (MPPI, Williams et al., ICRA 2017) planning on
the project's own compiled kernel from copies of the true aircraft
(``FaultTask.copy_from``): the damaged and perturbed aircraft, its latched jams, and the
turbulence and sensor noise it will meet. Its rollouts are therefore exact predictions of
the flight under the same actions. It knows what no deployable controller may know, so it
is *privileged* (``privileged = True``): tables mark it, and no "best deployable" ranking
counts it.

A naive planner is no ceiling (a zero prior scores below LQR, and a horizon of a few
seconds does not see a slow loss of speed ending in a stall), so it plans around a feedback
prior and costs what lies past its horizon:

- **Prior.** An LQR with integral action (``baselines.lqr.design_lqr``, the ``lqr``
  baseline's design) on the *true* aircraft: about the true pre-failure trim, and from the
  failure's onset on the true damaged aircraft with the effectors that still work, about
  its post-failure trim at the pre-failure condition (or the pre-failure trim where there is
  none, as ``lqr`` does). Inside every rollout it runs closed loop on the rollout's own
  state, with its own integrators.
- **Samples.** Smooth (first-order filtered) offsets on the prior's actions, ``samples``
  rollouts of ``horizon_s`` each, every ``replan_every`` decisions; one sample is the plan
  itself. The MPPI update is taken only when a sample beats the plan by ``margin`` reward
  per step of the horizon; otherwise the plan decays towards the prior (by ``decay``), so
  that the sampling noise does not leak into the commands of a flight the prior flies well.
- **Cost.** The env's reward, negated, with a crash costing every step left in the episode
  (a lost episode scores 0), and past the horizon the last step's reward held for
  ``tail_s``: a plan drifting towards the envelope's edge pays for it before it gets there.

It acts on the true state too (the prior reads the plant, not the observation).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from fault_aircraft_env.failures import EngineFailure, SurfaceJam
from fault_aircraft_env.simulate import actuator_table
from fault_aircraft_env.state import Y
from fault_aircraft_env.task import ACTION_AUTHORITY, FaultTask
from fault_aircraft_env.trim import TrimError, post_failure_model, trim_for_failures

from .base import PolicyError
from .lqr import _RIGID, ALLOWED, LQRDesign, SoftStabilizerLQRPolicy, allowed_for, design_lqr, effective_lags
from .pca import PCAPolicy, pca_throttles

#: the pitch-loop relaxation of the LQR prior's design without the elevator (``lqr``'s)
SLOW_PITCH_RELAX = 2.0

__all__ = ["PlannerPolicy"]


@dataclasses.dataclass
class _Prior:
    """One LQR law in batch form: ``cmd = u0 - K [x_rigid - x0, u_act - u0, z]``; or, with
    ``pca`` set, the propulsion-only law of ``baselines.pca`` (z[:, 0] its integral)."""

    K: np.ndarray  # (6, 19)
    x0: np.ndarray  # (10,)
    u0: np.ndarray  # (6,)
    lim: np.ndarray  # (3,) integrator limits
    pca: dict[str, float] | None = None

    @classmethod
    def of(cls, des: LQRDesign) -> _Prior:
        return cls(des.padded_gain(), des.x0[list(_RIGID)].copy(), des.u0.copy(), 5.0 * des.allowed_integral)

    @classmethod
    def propulsion_only(cls) -> _Prior:
        return cls(np.zeros((6, 19)), np.zeros(10), np.zeros(6), np.zeros(3), PCAPolicy.DEFAULT_GAINS)


class PlannerPolicy:
    """``planner`` (see the module docstring). Built on the env it flies (it reads the true
    state of ``env.task``, or ``env.unwrapped.task``), one plan per aircraft of its batch."""

    name = "planner"
    privileged = True
    oracle = True

    def __init__(
        self,
        task: FaultTask,
        samples: int = 32,
        horizon_s: float = 2.5,
        replan_every: int = 4,
        noise: float = 0.2,
        temperature: float = 0.02,
        smoothing: float = 0.8,
        tail_s: float = 10.0,
        margin: float = 0.01,
        decay: float = 0.5,
        seed: int = 0,
    ):
        for key, v, ok in (
            ("samples", samples, isinstance(samples, int) and 2 <= samples <= 4096),
            ("replan_every", replan_every, isinstance(replan_every, int) and replan_every >= 1),
            ("horizon_s", horizon_s, math.isfinite(horizon_s) and horizon_s > 0),
            ("noise", noise, math.isfinite(noise) and noise >= 0),
            ("temperature", temperature, math.isfinite(temperature) and temperature > 0),
            ("smoothing", smoothing, 0.0 <= smoothing < 1.0),
            ("tail_s", tail_s, math.isfinite(tail_s) and tail_s >= 0),
            ("margin", margin, math.isfinite(margin) and margin >= 0),
            ("decay", decay, 0.0 <= decay <= 1.0),
        ):
            if not ok:
                raise PolicyError(f"planner: {key} = {v!r} is out of range")
        self.task = task
        self.config = task.config
        self.samples = samples
        self.horizon = max(1, round(horizon_s / self.config.dt))
        self.replan_every = replan_every
        self.noise = noise
        self.temperature = temperature
        self.smoothing = smoothing
        self.tail = tail_s / self.config.dt
        self.margin = margin
        self.decay = decay
        self._rng = np.random.default_rng(seed)
        self._table = actuator_table(task.params)
        self._lags = None if self.config.ideal_actuators else effective_lags(self._table, ALLOWED)
        self._plan_task = FaultTask(self.config, samples)
        self._resize(0)

    @classmethod
    def for_env(cls, env: Any, **kwargs: Any) -> PlannerPolicy:
        task = getattr(env, "task", None)
        if task is None:
            task = getattr(getattr(env, "unwrapped", None), "task", None)
        if not isinstance(task, FaultTask):
            raise PolicyError("planner is privileged: it needs the FaultAircraft env it flies (its task), not a copy")
        return cls(task, **kwargs)

    def _resize(self, n: int) -> None:
        self._plan = np.zeros((n, self.horizon, 6))
        self._steps = np.zeros(n, dtype=int)
        self._z = np.zeros((n, 3))
        self._prior: list[_Prior | None] = [None] * n
        self._switched = np.zeros(n, dtype=bool)
        self.diagnostics: list[dict[str, Any]] = [{} for _ in range(n)]

    def reset(self) -> None:
        self._resize(0)

    # -- the SB3 PolicyPredictor protocol ---------------------------------------------------
    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        task = self.task
        n = task.n
        obs = np.asarray(observation)
        single = obs.ndim == 1
        if (1 if single else obs.shape[0]) != n:
            raise PolicyError(f"planner flies the {n} aircraft of its env; got {obs.shape[0]} observations")
        if len(self._prior) != n:
            self._resize(n)
        starts = np.ones(n, bool) if episode_start is None else np.asarray(episode_start, bool).reshape(n)
        actions = np.zeros((n, 6))
        for i in range(n):
            if starts[i] or self._prior[i] is None:
                self._start(i)
            if task.CODE[i] != 0:
                continue
            if not self._switched[i] and task.T[i] >= task.ONSET[i]:
                self._switch(i)
            if self._steps[i] % self.replan_every == 0:
                self._replan(i)
            prior = self._prior[i]
            assert prior is not None
            a, self._z[i] = _prior_actions(prior, task, np.s_[i : i + 1], self._z[i : i + 1], self._table)
            actions[i] = np.clip(a[0] + self._plan[i, 0], -1.0, 1.0)
            self._plan[i, :-1] = self._plan[i, 1:]
            self._plan[i, -1] = 0.0
            self._steps[i] += 1
        out = actions.astype(np.float32)
        return (out[0] if single else out), state

    # -- design -------------------------------------------------------------------------------
    def _start(self, i: int) -> None:
        task = self.task
        tr = task.trims[i]
        if tr is None:
            raise PolicyError("planner: the env has not been reset")
        self._prior[i] = _Prior.of(self._design(task.aircraft[i], tr, np.arange(6)))
        self._z[i] = 0.0
        self._plan[i] = 0.0
        self._steps[i] = 0
        self._switched[i] = False
        self.diagnostics[i] = {}

    def _switch(self, i: int) -> None:
        """At the onset: the prior on the true damaged aircraft with the effectors still
        working, about its post-failure trim at the pre-failure condition, or where there is
        none about the pre-failure trim, its integrators taking up the offset (as ``lqr``
        does with the failure it identifies)."""
        task = self.task
        self._switched[i] = True
        pre = task.trims[i]
        assert pre is not None
        damaged, failures, freeze = post_failure_model(task.aircraft[i], task.failures[i], pre)
        out = {f.channel for f in failures if isinstance(f, SurfaceJam)}
        out |= {f.engine - 1 for f in failures if isinstance(f, EngineFailure) and f.thrust_remaining == 0.0}
        healthy = np.array([c for c in range(6) if c not in out])
        if set(healthy.tolist()) <= {0, 1}:  # the throttles are all that is left: fly it as NASA's PCA
            self._prior[i] = _Prior.propulsion_only()
            self._z[i] = 0.0
            self.diagnostics[i]["planner"] = "only the throttles are left: planning about the propulsion-only law"
            return
        try:
            post = trim_for_failures(damaged, pre.condition, failures, pre.u, freeze, pre.values)
            note = "planning about the post-failure trim"
        except TrimError as exc:
            post, note = pre, f"no post-failure trim at the condition ({exc}); planning about the pre-failure trim"
        post = dataclasses.replace(post, x=post.x.copy())
        post.x[8] = 0.0  # heading is fed back as the error to the reference
        try:
            des = self._design(damaged, post, healthy)
        except PolicyError as exc:
            self.diagnostics[i]["planner"] = f"{exc}; kept the cruise prior"
            return
        self._prior[i] = _Prior.of(des)
        self.diagnostics[i]["planner"] = note

    def _design(self, params, trim, healthy) -> LQRDesign:
        # the weights of lqr_soft_stab, the strongest LQR where the elevator is lost
        allowed = allowed_for(ALLOWED, healthy, SLOW_PITCH_RELAX, SoftStabilizerLQRPolicy.STABILIZER_RESTRAINT)
        try:
            return design_lqr(params, trim, healthy, self.config.dt, self._lags, allowed)
        except (PolicyError, ValueError, np.linalg.LinAlgError) as exc:
            raise PolicyError(f"planner: no LQR prior with effectors {list(healthy)}: {exc}") from None

    # -- planning -----------------------------------------------------------------------------
    def _replan(self, i: int) -> None:
        """One MPPI update of aircraft i's plan from ``samples`` rollouts of the true aircraft."""
        P, task, K, H = self._plan_task, self.task, self.samples, self.horizon
        prior = self._prior[i]
        assert prior is not None
        P.copy_from(task, i)
        white = self._rng.standard_normal((K, H, 6))
        eps = np.empty_like(white)
        eps[:, 0] = white[:, 0]
        for k in range(1, H):  # smooth offsets: a first-order filter along the horizon
            eps[:, k] = self.smoothing * eps[:, k - 1] + math.sqrt(1.0 - self.smoothing**2) * white[:, k]
        eps *= self.noise
        eps[0] = 0.0  # the plan itself is one of the samples
        offsets = self._plan[i][None] + eps
        z = np.repeat(self._z[i : i + 1], K, axis=0)
        cost = np.zeros(K)
        alive = np.ones(K, dtype=bool)
        last = np.zeros(K)
        steps_left = self.config.episode_steps - round(float(task.T[i]) / self.config.dt)
        for k in range(min(H, steps_left)):
            a, z = _prior_actions(prior, P, np.s_[:], z, self._table)
            P.step(np.clip(a + offsets[:, k], -1.0, 1.0), active=alive)
            ended = alive & (P.CODE != 0)
            cost[alive] -= P.R[alive]
            last[alive] = P.R[alive]
            cost[ended] += self.config.episode_steps  # a lost episode scores nothing
            alive &= ~ended
        cost[alive] -= last[alive] * min(self.tail, max(steps_left - H, 0))
        if cost.min() > cost[0] - self.margin * H:  # no sample is clearly better: back towards the prior
            self._plan[i] *= self.decay
            return
        w = np.exp(-(cost - cost.min()) / (self.temperature * max(1.0, abs(cost.min()))))
        w /= w.sum()
        self._plan[i] = np.einsum("k,khc->hc", w, offsets)


def _prior_actions(prior: _Prior, task: FaultTask, rows, z: np.ndarray, table: np.ndarray):
    """The prior's actions for ``rows`` of ``task`` (read from its true state) and the
    integrators after this step."""
    X = task.X[rows]
    ref = task.REF[rows]
    if prior.pca is not None:
        return _pca_actions(prior.pca, task, rows, X, ref, z, table)
    dx = X[:, list(_RIGID)] - prior.x0
    psi_err = (X[:, 8] - ref[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
    dx[:, 8] = psi_err
    h_err = X[:, 11] - ref[:, 0]
    dx[:, 9] = h_err
    err = np.stack([h_err, task.Y[rows][:, Y.V] - ref[:, 1], psi_err], axis=1)
    z_next = np.clip(z + err * task.config.dt, -prior.lim, prior.lim)
    v = np.concatenate([dx, task.ACT[rows] - prior.u0, z], axis=1)
    cmd = prior.u0 - v @ prior.K.T  # with the integrators before this step, as ``lqr``
    return _actions(task, rows, cmd, table), z_next


def _actions(task: FaultTask, rows, cmd: np.ndarray, table: np.ndarray) -> np.ndarray:
    """The env's actions (unclipped) for effector commands ``cmd`` of ``rows``, in its action mode."""
    if task.config.action_mode == "absolute":
        return 2.0 * (cmd - table[:, 0]) / (table[:, 1] - table[:, 0]) - 1.0
    return (cmd - task.A_TRIM[rows]) / ACTION_AUTHORITY


def _pca_actions(gains, task: FaultTask, rows, X, ref, z, table):
    """The propulsion-only law's actions: the throttles of ``pca_throttles``, the surfaces at the trim."""
    Yr = task.Y[rows]
    psi_err = (X[:, 8] - ref[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
    u_trim = task.A_TRIM[rows]
    thr, gi = pca_throttles(
        gains,
        u_trim,
        Yr[:, Y.V],
        Yr[:, Y.gamma],
        X[:, 11] - ref[:, 0],
        psi_err,
        X[:, 3],
        X[:, 4],
        X[:, 5],
        X[:, 6],
        z[:, 0],
        task.config.dt,
    )
    cmd = u_trim.copy()
    cmd[:, :2] = thr
    z_next = z.copy()
    z_next[:, 0] = gi
    return _actions(task, rows, cmd, table), z_next
