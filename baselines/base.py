"""The policy frame every classical baseline uses.

A :class:`ClassicalPolicy` implements SB3's ``PolicyPredictor`` protocol
(``predict(observation, state=None, episode_start=None, deterministic=True)``) for one
observation or a batch, keeping per-env episode context (the pre-failure trim, the
clock, what the fault-detection signal has reported). Policies see only the
observation, documented in ``FaultAircraftEnv``: the physical state is decoded from
it here (air data, attitudes, rates, effector positions), never read from the plant.
They know the nominal aircraft model and the env's configuration (decision step and
action mapping), nothing of the failure beyond the detection flags.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from fault_aircraft_env.failures import EngineFailure, Failure, SurfaceJam
from fault_aircraft_env.params import AircraftParams
from fault_aircraft_env.simulate import actuator_table
from fault_aircraft_env.state import X
from fault_aircraft_env.task import (
    ACTION_AUTHORITY,
    N_OBS,
    O_AIRSPEED,
    O_ALPHA,
    O_ALT,
    O_BETA,
    O_FDI,
    O_H_ERR,
    O_HDOT,
    O_INT,
    O_P,
    O_PHI,
    O_POS,
    O_PSI_ERR,
    O_Q,
    O_R,
    O_THETA,
    O_V_ERR,
    OBS_OFFSET,
    OBS_SCALE,
    TaskConfig,
)
from fault_aircraft_env.trim import FlightCondition, TrimError, TrimResult, trim_normal

__all__ = [
    "ClassicalPolicy",
    "Decoded",
    "DecodedBatch",
    "EpisodeContext",
    "PolicyError",
    "decode",
    "decode_batch",
    "env_setup",
]

_SURFACE_OF = {2: "elevator", 3: "aileron", 4: "rudder", 5: "stabilizer"}


class PolicyError(ValueError):
    """A policy asked to act on an env it was not designed for, or an impossible design."""


@dataclasses.dataclass
class Decoded:
    """Physical quantities read from one observation (SI units, radians)."""

    x: np.ndarray  # the 12-state vector; x_N, y_E are unobserved (0), psi is relative to the reference
    h_err: float
    V: float
    V_err: float
    psi_err: float
    alpha: float
    beta: float
    positions: np.ndarray  # effector positions (6)
    detected: np.ndarray  # bool (6)
    h_dot: float = 0.0  # climb rate, m/s (inertial: the observation's, not from the air data)


@dataclasses.dataclass
class DecodedBatch:
    """:class:`Decoded` for a batch of observations: each field with a leading batch axis."""

    x: np.ndarray
    h_err: np.ndarray
    V: np.ndarray
    V_err: np.ndarray
    psi_err: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    positions: np.ndarray
    detected: np.ndarray
    h_dot: np.ndarray

    def row(self, i: int) -> Decoded:
        return Decoded(
            x=self.x[i].copy(),
            h_err=float(self.h_err[i]),
            V=float(self.V[i]),
            V_err=float(self.V_err[i]),
            psi_err=float(self.psi_err[i]),
            alpha=float(self.alpha[i]),
            beta=float(self.beta[i]),
            positions=self.positions[i].copy(),
            detected=self.detected[i].copy(),
            h_dot=float(self.h_dot[i]),
        )


def decode_batch(obs: np.ndarray, table: np.ndarray) -> DecodedBatch:
    """Invert the observation scaling of ``FaultAircraftEnv`` for a batch (n, N_OBS), with the
    env's own layout (``task.OBS_SCALE``, ``task.OBS_OFFSET``): one definition, so the
    baselines cannot misread the aircraft when it changes. Row-wise, so a row decodes the same
    whatever batch it is in."""
    o = np.asarray(obs, dtype=np.float64)
    v = o[:, :O_INT] * OBS_SCALE + OBS_OFFSET
    alpha, beta = v[:, O_ALPHA], v[:, O_BETA]
    V = v[:, O_AIRSPEED]
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    x = np.zeros((o.shape[0], 12))
    x[:, X.u] = V * ca * cb
    x[:, X.v] = V * sb
    x[:, X.w] = V * sa * cb
    x[:, X.p], x[:, X.q], x[:, X.r] = v[:, O_P], v[:, O_Q], v[:, O_R]
    x[:, X.phi], x[:, X.theta], x[:, X.psi] = v[:, O_PHI], v[:, O_THETA], v[:, O_PSI_ERR]
    x[:, X.h] = v[:, O_ALT]
    lo, hi = table[:, 0], table[:, 1]
    return DecodedBatch(
        x=x,
        h_err=v[:, O_H_ERR],
        V=V,
        V_err=v[:, O_V_ERR],
        psi_err=v[:, O_PSI_ERR],
        alpha=alpha,
        beta=beta,
        positions=lo + 0.5 * (o[:, O_POS : O_POS + 6] + 1.0) * (hi - lo),
        detected=o[:, O_FDI : O_FDI + 6] > 0.5,
        h_dot=v[:, O_HDOT],
    )


def decode(obs: np.ndarray, table: np.ndarray) -> Decoded:
    """Invert the observation scaling of ``FaultAircraftEnv`` for one observation
    (psi is relative to the reference heading; x_N, y_E are unobserved and 0)."""
    return decode_batch(np.asarray(obs)[None, :], table).row(0)


def env_setup(env: Any) -> tuple[TaskConfig, AircraftParams]:
    """The task configuration and nominal parameters of a FaultAircraft env (single,
    batched, wrapped or the SB3 adapter); a clear error for anything else."""
    seen = env
    for _ in range(10):
        if hasattr(seen, "config") and isinstance(seen.config, TaskConfig) and hasattr(seen, "task"):
            return seen.config, seen.task.params
        nxt = getattr(seen, "venv", None) or getattr(seen, "env", None) or getattr(seen, "unwrapped", None)
        if nxt is None or nxt is seen:
            break
        seen = nxt
    space = getattr(env, "observation_space", None)
    raise PolicyError(
        f"the classical baselines fly FaultAircraft-v0 only; got {type(env).__name__} with observation space {space}"
    )


@dataclasses.dataclass
class EpisodeContext:
    """What a policy remembers within one episode of one env."""

    trim: TrimResult | None
    condition: FlightCondition
    t: float = 0.0
    detected: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(6, dtype=bool))
    t_detect: float | None = None
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)
    index: int = 0  # the env's row in the batch


class ClassicalPolicy:
    """Base class: decode, keep per-env context, map commands to actions.

    Subclasses implement :meth:`command` (effector commands, SI/rad) and may override
    :meth:`on_detection`. ``diagnostics[i]`` holds per-env notes (e.g. "no post-failure
    trim: ...") for the evaluator.
    """

    name = "classical"
    oracle = False  # classical baselines never read the plant's hidden failure truth

    def __init__(self, config: TaskConfig, params: AircraftParams):
        self.config = config
        self.params = params
        self.table = actuator_table(params)
        self.dt = config.dt
        # a jammed surface counts as moved (and is identified again) when its observed position
        # changes by more than 0.1 deg or five standard deviations of the position sensor's
        # noise, whichever is larger: with the hard suite's noise, a 0.1 deg threshold fired on
        # the noise alone, and LQR and SDRE redesigned at almost every step
        half_travel = 0.5 * (self.table[:, 1] - self.table[:, 0])
        self._reidentify = np.maximum(self.JAM_REIDENTIFY_RAD, 5.0 * config.sensor_noise * half_travel)
        self._ctx: list[EpisodeContext | None] = []
        self.diagnostics: list[dict[str, Any]] = []
        self._resize(0)

    @classmethod
    def for_env(cls, env: Any, **kwargs: Any) -> ClassicalPolicy:
        config, params = env_setup(env)
        return cls(config, params, **kwargs)

    # -- the SB3 PolicyPredictor protocol ---------------------------------------------------
    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs
        if batch.ndim != 2 or batch.shape[1] != N_OBS:
            raise PolicyError(
                f"{self.name} expects FaultAircraft-v0 observations of shape ({N_OBS},) or "
                f"(n_envs, {N_OBS}); got {obs.shape}"
            )
        n = batch.shape[0]
        if len(self._ctx) != n:
            self._ctx = [None] * n
            self.diagnostics = [{} for _ in range(n)]
            self._resize(n)
        starts = np.zeros(n, dtype=bool) if episode_start is None else np.asarray(episode_start, bool).reshape(n)
        D = decode_batch(batch, self.table)
        for i in np.flatnonzero(starts | np.array([c is None for c in self._ctx])):
            self.diagnostics[i] = {}
            self._ctx[i] = self._start(D.row(i), i)
            self._det[i] = False
            self._jam_pos[i] = np.nan
        # a newly detected effector, or a detected surface still moving (detection can precede
        # the jam's travel): identify the failure again where it now is
        surf = self._det.copy()
        surf[:, :2] = False
        moved = surf & (np.abs(D.positions - self._jam_pos) > self._reidentify)
        for i in np.flatnonzero((D.detected & ~self._det).any(axis=1) | moved.any(axis=1)):
            ctx = self._ctx[i]
            self._det[i] |= D.detected[i]
            ctx.detected = self._det[i].copy()
            if ctx.t_detect is None:
                ctx.t_detect = ctx.t
            self._jam_pos[i] = np.where(self._det[i], D.positions[i], np.nan)
            try:
                self.on_detection(ctx, D.row(i), self.diagnostics[i])
            except PolicyError as exc:
                # no design for what is left (every surface frozen, say): the policy flies on
                # with the one it had, and says so, rather than stopping the evaluation
                self.diagnostics[i]["fallback"] = f"{exc}; kept the design from before the detection"
        cmd = self.command_batch(D)
        actions = self._to_action(cmd)
        for ctx in self._ctx:
            ctx.t += self.dt
        return (actions[0] if single else actions), state

    #: entries of :meth:`controller_state`: error integrators as fractions of their limits
    #: (altitude, airspeed, heading; 0 for policies without integrators), then 1 once the
    #: policy has switched to its post-failure design (after the detection signal)
    N_CONTROLLER_STATE = 4

    def controller_state(self) -> np.ndarray:
        """What the policy remembers that the observation lacks, per env, (n, 4) in [-1, 1]:
        a residual agent learning a correction to this policy sees it (``agents.residual``)."""
        out = np.zeros((len(self._ctx), self.N_CONTROLLER_STATE), dtype=np.float32)
        out[:, :3] = self._integrators()
        out[:, 3] = [c is not None and c.t_detect is not None for c in self._ctx]
        return out

    def _integrators(self) -> np.ndarray:
        """The error integrators as fractions of their limits, (n, 3); none by default."""
        return np.zeros((len(self._ctx), 3))

    def command_batch(self, D: DecodedBatch) -> np.ndarray:
        """Effector commands (n, 6) for the batch; by default :meth:`command` env by env.
        Policies whose law is the same matrix arithmetic for every env override it."""
        return np.array([self.command(ctx, D.row(i)) for i, ctx in enumerate(self._ctx)])

    def _resize(self, n: int) -> None:
        """Per-env arrays for a batch of n (subclasses add their own)."""
        self._det = np.zeros((n, 6), dtype=bool)
        self._jam_pos = np.full((n, 6), np.nan)
        self._trim_u = np.zeros((n, 6))

    def reset(self) -> None:
        """Forget all episode context (the next predict starts new episodes)."""
        self._ctx = []
        self.diagnostics = []
        self._resize(0)

    # -- helpers for subclasses --------------------------------------------------------------
    def _start(self, d: Decoded, i: int) -> EpisodeContext:
        cond = FlightCondition(altitude_m=float(d.x[11]), mach=None, airspeed_m_s=float(d.V))
        try:
            tr = trim_normal(self.params, cond)
        except TrimError as exc:
            raise PolicyError(f"{self.name}: no pre-failure trim at the observed flight condition: {exc}") from exc
        ctx = EpisodeContext(trim=tr, condition=cond, index=i)
        self._trim_u[i] = tr.u
        self.on_start(ctx, d)
        return ctx

    JAM_REIDENTIFY_RAD = math.radians(0.1)

    def _to_action(self, cmd: np.ndarray) -> np.ndarray:
        """Actions (n, 6) for commands (n, 6), in the env's action mode."""
        lo, hi = self.table[:, 0], self.table[:, 1]
        if self.config.action_mode == "absolute":
            a = 2.0 * (cmd - lo) / (hi - lo) - 1.0
        else:
            a = (cmd - self._trim_u) / ACTION_AUTHORITY
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def identified_failures(self, ctx: EpisodeContext, d: Decoded) -> tuple[Failure, ...]:
        """Failures as the detection signal reports them: a detected engine is taken as a
        full loss; a detected surface as jammed where it is now observed."""
        out: list[Failure] = []
        for c in np.flatnonzero(ctx.detected):
            if c < 2:
                out.append(EngineFailure(engine=int(c) + 1, onset_s=0.0))
            else:
                out.append(SurfaceJam(surface=_SURFACE_OF[int(c)], onset_s=0.0, angle_rad=float(d.positions[c])))
        return tuple(out)

    # -- to implement -------------------------------------------------------------------------
    def on_start(self, ctx: EpisodeContext, d: Decoded) -> None:
        """Called at the first observation of an episode."""

    def on_detection(self, ctx: EpisodeContext, d: Decoded, diag: dict[str, Any]) -> None:
        """Called when the detection signal reports a new failed effector."""

    def command(self, ctx: EpisodeContext, d: Decoded) -> np.ndarray:
        raise NotImplementedError
