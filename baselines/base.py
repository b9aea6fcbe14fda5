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
from fault_aircraft_env.task import ACTION_AUTHORITY, N_OBS, O_FDI, O_POS, TaskConfig
from fault_aircraft_env.trim import FlightCondition, TrimError, TrimResult, trim_normal

__all__ = ["ClassicalPolicy", "Decoded", "EpisodeContext", "PolicyError", "decode", "env_setup"]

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


def decode(obs: np.ndarray, table: np.ndarray) -> Decoded:
    """Invert the observation scaling of ``FaultAircraftEnv`` (see its docstring)."""
    o = np.asarray(obs, dtype=np.float64)
    h_err = 100.0 * o[0]
    V_err = 10.0 * o[1]
    psi_err = 0.5 * o[2]
    phi, theta = 0.5 * o[3], 0.5 * o[4]
    alpha, beta = 0.1 * o[5], 0.1 * o[6]
    p, q, r = 0.5 * o[7], 0.5 * o[8], 0.5 * o[9]
    h = 4000.0 + 1000.0 * o[11]
    V = 160.0 + 40.0 * o[12]
    x = np.zeros(12)
    x[0] = V * math.cos(alpha) * math.cos(beta)
    x[1] = V * math.sin(beta)
    x[2] = V * math.sin(alpha) * math.cos(beta)
    x[3:6] = (p, q, r)
    x[6:9] = (phi, theta, psi_err)
    x[11] = h
    lo, hi = table[:, 0], table[:, 1]
    positions = lo + 0.5 * (o[O_POS : O_POS + 6] + 1.0) * (hi - lo)
    return Decoded(
        x=x,
        h_err=h_err,
        V=V,
        V_err=V_err,
        psi_err=psi_err,
        alpha=alpha,
        beta=beta,
        positions=positions,
        detected=o[O_FDI : O_FDI + 6] > 0.5,
    )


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
    jam_positions: np.ndarray | None = None  # effector positions when the failure was last identified
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)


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
        self._ctx: list[EpisodeContext | None] = []
        self.diagnostics: list[dict[str, Any]] = []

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
        starts = np.zeros(n, dtype=bool) if episode_start is None else np.asarray(episode_start, bool).reshape(n)
        actions = np.empty((n, 6), dtype=np.float32)
        for i in range(n):
            if starts[i] or self._ctx[i] is None:
                self._ctx[i] = self._start(batch[i])
                self.diagnostics[i] = {}
            ctx = self._ctx[i]
            d = decode(batch[i], self.table)
            new = d.detected & ~ctx.detected
            if new.any() or self._jam_moved(ctx, d):
                ctx.detected = ctx.detected | d.detected
                if ctx.t_detect is None:
                    ctx.t_detect = ctx.t
                ctx.jam_positions = d.positions.copy()
                self.on_detection(ctx, d, self.diagnostics[i])
            cmd = self.command(ctx, d)
            actions[i] = self._to_action(ctx, cmd)
            ctx.t += self.dt
        return (actions[0] if single else actions), state

    def reset(self) -> None:
        """Forget all episode context (the next predict starts new episodes)."""
        self._ctx = []
        self.diagnostics = []

    # -- helpers for subclasses --------------------------------------------------------------
    def _start(self, obs: np.ndarray) -> EpisodeContext:
        d = decode(obs, self.table)
        cond = FlightCondition(altitude_m=float(d.x[11]), mach=None, airspeed_m_s=float(d.V))
        try:
            tr = trim_normal(self.params, cond)
        except TrimError as exc:
            raise PolicyError(f"{self.name}: no pre-failure trim at the observed flight condition: {exc}") from exc
        ctx = EpisodeContext(trim=tr, condition=cond)
        self.on_start(ctx, d)
        return ctx

    JAM_REIDENTIFY_RAD = math.radians(0.1)

    def _jam_moved(self, ctx: EpisodeContext, d: Decoded) -> bool:
        """A detected surface still moving (detection can precede the jam's travel):
        identify it again where it now is."""
        if ctx.jam_positions is None:
            return False
        surf = ctx.detected.copy()
        surf[:2] = False
        return bool(np.any(np.abs(d.positions[surf] - ctx.jam_positions[surf]) > self.JAM_REIDENTIFY_RAD))

    def _to_action(self, ctx: EpisodeContext, cmd: np.ndarray) -> np.ndarray:
        lo, hi = self.table[:, 0], self.table[:, 1]
        if self.config.action_mode == "absolute":
            a = 2.0 * (cmd - lo) / (hi - lo) - 1.0
        else:
            a = (cmd - ctx.trim.u) / ACTION_AUTHORITY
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
