"""``FaultAircraft-v0``: the Gymnasium face of the fault-recovery task (one aircraft)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .checks import check_count
from .physics import PHYSICS_VERSION
from .render import Dashboard
from .state import Y
from .task import N_OBS, OBS_CLIP, FaultTask, TaskConfig

__all__ = ["INFO_MODES", "FaultAircraftEnv", "check_action", "check_info_mode"]


_FAST_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))


def check_action(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """The action as float64, or a ValueError that names the problem (NaN, inf, shape, dtype)."""
    if type(action) is np.ndarray and action.shape == shape and action.dtype in _FAST_DTYPES:
        arr = action.astype(np.float64)
        if math.isfinite(np.add.reduce(arr, axis=None)):  # the usual case, checked in one pass
            return arr
    try:
        arr = np.asarray(action)
    except (ValueError, TypeError) as exc:  # ragged lists and the like
        raise ValueError(f"action must be a real numeric array of shape {shape}, got {action!r}: {exc}") from None
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"action must be a real numeric array of shape {shape}, got dtype {arr.dtype}: {action!r}")
    if arr.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {arr.shape}")
    arr = arr.astype(np.float64)
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr)).ravel().tolist()
        raise ValueError(
            f"action contains NaN or inf at index {bad}: {action!r}; actions must be finite "
            "(values outside [-1, 1] are clipped)"
        )
    return arr


INFO_MODES = ("full", "flat")


def check_info_mode(mode: Any) -> str:
    """``info_mode``: "full" (the nested info, specs and reasons included) or "flat" (numeric
    arrays only, every key stackable: ``FaultTask.info_flat_batch``)."""
    if mode not in INFO_MODES:
        raise ValueError(f"info_mode = {mode!r}: allowed {', '.join(map(repr, INFO_MODES))}")
    return mode


def truthful_spec(spec, episode_steps: int):
    """``spec`` as ``gym.make`` sets it, with ``max_episode_steps`` the episode this env runs:
    the id is registered without a time limit, because the env truncates itself at
    ``episode_s`` and a registered limit would cut a longer episode short."""
    if spec is None or spec.max_episode_steps is not None:
        return spec
    return dataclasses.replace(spec, max_episode_steps=episode_steps)


class FaultAircraftEnv(gym.Env):
    """Recover a twin-engine transport from an in-flight failure and hold cruise.

    The aircraft is the nonlinear 6DOF transport of Dagkiran (ITU 2011), integrated
    with RK4 (``fault_aircraft_env.dynamics``). An episode starts in trimmed, level
    cruise (by default 3500-4500 m, Mach 0.45-0.55, any heading; the thesis' condition
    is 4000 m, Mach 0.5). At a random onset (5-15 s) a failure hits: one engine loses
    all thrust over 5 s (and windmills), the rudder jams (-8..8 deg, including the
    thesis' 2 deg; beyond about 6.5 deg no post-failure trim exists at the
    pre-failure condition and ``info["trimmable_at_condition"]`` is False) or the
    elevator jams (-2..10 deg, including 8 and 0 deg). The policy must hold the
    pre-failure altitude, airspeed and heading, wings level and with small sideslip,
    to the end of the episode, with whatever effectors still work.

    **Timing.** Decisions at ``control_hz`` = 20 Hz; each is ``n_substeps`` = 1 RK4
    step of 0.05 s that sees the effectors where their lags put them at its stage times
    and is split where a failure starts (the thesis used 0.02 s steps; its crash times
    are reproduced within the 0.15 s the tests allow). Episodes
    last ``episode_s`` = 60 s = 1200 steps (``env.spec.max_episode_steps``), at
    least 45 s after the failure. Uncontrolled, the aircraft banks beyond 60 deg 3-42 s
    after an engine loss or rudder jam (median 12 s over the default suite), well
    before its 35-46 s fall to the ground (the thesis' crash times, reproduced with
    ``envelope_limits=False``). The post-failure dynamics (Dutch roll 4.5 s, short
    period 3.4 s, the spiral divergence) all play out inside an episode.

    **Action** ``Box(-1, 1, (6,), float32)``, channels (dT1, dT2, de, da, dr, ih), clipped
    to [-1, 1]. In ``action_mode="trim_offset"`` (default) the command is
    ``trim + a * authority``, authority = (1, 1, 25 deg, 25 deg, 30 deg, 9 deg), so
    ``a = 0`` holds the pre-failure trim; in ``"absolute"`` the range [-1, 1] maps linearly
    onto each effector's travel. Commands are then clipped to travel (throttle 0..1,
    de -30..20 deg, da +-25 deg, dr +-30 deg, ih -14..4 deg) and pass the actuators:
    rate limits (surfaces 40 deg/s, stabilizer 1 deg/s, throttle 0.5 /s) and first-order
    lags (0.05 s, 0.1 s, engine spool 1.5 s), or act at once with ``ideal_actuators``.
    A jammed surface ignores its command. NaN or inf actions raise ``ValueError``.

    **Observation** ``Box(-10, 10, (28,), float32)``, each entry value / scale, clipped:

    =====  ===========  =====================================================  ============
    idx    name         meaning                                                scale
    =====  ===========  =====================================================  ============
    0      h_err        altitude - reference                                   100 m
    1      V_err        airspeed - reference                                   10 m/s
    2      psi_err      heading - reference, wrapped to [-pi, pi)              0.5 rad
    3-4    phi, theta   bank, pitch                                            0.5 rad
    5-6    alpha, beta  angle of attack, sideslip                              0.1 rad
    7-9    p, q, r      body rates                                             0.5 rad/s
    10     h_dot        climb rate                                             20 m/s
    11     altitude     h - 4000 m (air data)                                  1000 m
    12     airspeed     V - 160 m/s (air data)                                 40 m/s
    13-15  int_*        integrals of the three scaled tracking errors (h, V,   / 10 s
                        psi, each error over its reward scale), held in +-10
    16-21  pos_*        effector positions, -1..1 over travel                  travel
    22-27  fdi_*        fault-detection signal per effector (dT1 .. ih): 1     flag
                        once the failure is detected, after ``detection``
                        "delayed" (onset + ``detection_delay_s`` = 0.5 s),
                        "instant" or "none" (never)
    =====  ===========  =====================================================  ============

    Sensor noise (std ``sensor_noise``) and a per-episode bias (std ``sensor_bias``), in
    these scaled units, apply to entries 0-21; the detection flags are exact. The
    observation holds no failure truth beyond the detection signal; the failure itself
    (type, engine or surface, angle, onset) is only in ``info``.

    **Reward** per step in [0, 1] while flying, ``1 - sum_k w_k min(|e_k| / s_k, 1)``:

    ==========  =========  ======  =====================================
    term        weight     scale   error
    ==========  =========  ======  =====================================
    altitude    0.3        50 m    h - h_ref
    airspeed    0.2        5 m/s   V - V_ref
    heading     0.2        10 deg  psi - psi_ref
    bank        0.1        10 deg  phi
    sideslip    0.1        2 deg   beta
    smoothness  0.1        0.05    mean abs(a_t - a_(t-1)) over channels
    ==========  =========  ======  =====================================

    On termination the step reward is ``-crash_penalty`` (default: the episode length in
    steps, 1200), so any crash's return (at most steps flown - 1200 < 0) is worse than
    any flight that stays up to the time limit (>= 0). Weights and scales are
    constructor arguments; ``info["reward_terms"]`` holds each term.

    **Termination** (``info["termination"]``): "ground_impact" (h <= 0), "stall"
    (alpha > 14 deg or < -10 deg), "overspeed" (V > 250 m/s), "underspeed" (V < 60 m/s),
    "load_factor" (nz outside [-1, 2.5]), "attitude" (abs(phi) > 60 deg or abs(theta) > 45 deg),
    "altitude_loss" (more than ``max_altitude_loss_m`` = 1000 m below the reference;
    None disables it), "out_of_model" (the body x airspeed reached 0: tail first, alpha
    beyond +-90 deg, where the linear aerodynamics mean nothing) and "nonfinite" (the state
    blew up). ``envelope_limits=False`` keeps only ground impact, altitude loss, leaving the
    model and blow-ups (the thesis runs fly to the ground).
    The episode is truncated after ``episode_s`` by the env itself: the id is registered
    without a ``TimeLimit``, so ``gym.make("FaultAircraft-v0", episode_s=90)`` runs 90 s,
    and ``env.spec.max_episode_steps`` reports the episode's steps.

    **Info** (``info_mode="full"``, the default; ``"flat"`` gives the numeric keys only, the
    nested ones flattened, for batched clients that stack every key such as torchrl:
    ``FaultTask.info_flat_batch``): ``t`` (s), ``state`` (12 SI values, ``state.X``), ``effectors`` (6),
    ``airspeed``, ``alpha``, ``beta``, ``nz``, ``reference``, ``failure`` (the ground truth,
    a list of specs with onset), ``failure_active``, ``recoverable`` (whether a
    steady flight exists after the failure anywhere the aircraft can reach, from the trim
    solver, ``trim.recovery_after``; with ``recoverable_reason`` if not),
    ``trimmable_at_condition`` (whether it exists at the pre-failure condition),
    ``reward_terms``, ``termination``.

    **Reset options**: ``{"failure": spec | [spec, ...] | {"type": "none"}}`` fixes the
    failure, e.g. ``{"type": "engine_out", "engine": 1, "onset_s": 10.0, "ramp_s": 5.0,
    "thrust_remaining": 0.0}`` or ``{"type": "rudder_jam", "angle_deg": 2.0, "onset_s":
    10.0}`` (``"angle_deg": None`` freezes the surface where it is); ``{"initial":
    {"altitude_m", "mach", "heading_deg"}}`` fixes the start. The random draws happen
    either way, so options do not shift the rest of a seeded sequence.

    **Damage** (the same spec format): ``{"type": "effectiveness_loss", "surface": S,
    "effectiveness": k, "onset_s": t}`` (the surface moves, its derivatives scaled by k in
    [0, 1]); ``{"type": "icing", "eta": eta, "onset_s": t, "growth_s": g}`` (Bragg et al.'s
    model, eta in [0, 0.3] reached over g s: less lift and control power, more drag, a lower
    stall angle); ``{"type": "cg_shift", "dx_m": dx, "dy_m": dy, "onset_s": t, "growth_s":
    g}`` (forward and rightward, m); ``{"type": "vertical_tail_loss", "fraction": f,
    "onset_s": t}``; ``{"type": "wing_tip_loss", "side": "left" | "right", "span_fraction":
    f, "onset_s": t}`` (f up to 0.5). They combine with each other and with jams and engine
    losses; ``failure_types`` can draw them. Physics and sources: docs/aircraft.md, "Damage".
    ``model_uncertainty`` (relative scatter, default 0) draws the aircraft itself per
    episode: aerodynamic data, mass and inertia.

    **What a controller can know.** The observation is all a policy sees. Engine losses and
    jams raise their effector's detection flag (entries 22-27) after ``detection``; the
    classical baselines then redesign on the nominal model with that effector removed. Damage
    and model uncertainty raise nothing: the controller is not told what changed, and the
    baselines keep the nominal model (``env.unwrapped.params``), as a real flight control
    computer would. ``damage_detection="generic"`` adds ``info["damage_detected"]`` (that
    something changed, ``detection_delay_s`` after the first damage, never what). The truth
    (``info["failure"]``, and the aircraft flown, ``env.unwrapped.task.aircraft[0]``) is
    for scoring and analysis, not for a policy. ``info["recoverable"]`` is decided on the
    damaged, true aircraft's trims.

    **Disturbances**: ``turbulence`` None | "light" | "moderate" | "severe" (Dryden,
    MIL-F-8785C), a constant ``wind_ned_m_s``, sensor noise and bias. All off by default.

    **Version history** (the id stays ``FaultAircraft-v0``; the package version names the
    physics, and every run and result records it):

    - 0.1: initial release. Later within 0.1: an engine left with partial thrust keeps running
      and no longer windmills (only ``thrust_remaining > 0``; the hard suite is v2); every
      failure spec in ``info`` has the same keys; the batched env defaults to Gymnasium's
      NEXT_STEP autoreset.
    - 0.2: turbulence and sensor noise come from a per-episode counter-based generator inside
      the kernel (Philox), no longer from the env's numpy generator step by step, so a seed
      gives other gust and noise realizations (the same statistics; without turbulence and
      noise nothing changed); batched envs end their episodes at ``episode_s``.
    - 0.3: each RK4 step sees the effectors where their lags put them at its stage times and
      is split where a failure starts; one 0.05 s step per decision replaces two 0.025 s steps
      (every suite up one version, same scenarios).
    - 0.4: the damage failures, ``model_uncertainty``, ``damage_detection`` and ``info_mode``;
      every failure spec in ``info`` gains the damage keys (None where they do not apply);
      ``FaultAircraftHard-v0`` and ``FaultAircraftDamage-v0``; the ids are registered without a
      ``TimeLimit`` (``spec.max_episode_steps`` reports ``episode_s``). Without damage nothing
      changed, bit for bit.
    - 0.6 (``metadata["physics_version"]``): the damage from published data (docs/aircraft.md,
      "Damage"): icing from the Twin Otter sets of Bragg's group, with ``location`` "all",
      "wing" or "tail"; the wing-tip loss from a vortex-lattice table over this wing, its
      rolling moment from the wing's lift alone; the lost fin's and tip's masses after NASA's
      GTM T2, and the whole inertia tensor (Ixy, Iyz) in the equations of motion; the lost fin
      takes its shares of CYp and Cnp too; a perturbed aircraft keeps its fin's nominal arm; a
      tail-first flight ends ``"out_of_model"``. The damage suites are v2. Without damage nothing
      changed, bit for bit.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20, "physics_version": PHYSICS_VERSION}

    def __init__(self, render_mode: str | None = None, info_mode: str = "full", **config: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}: allowed {self.metadata['render_modes']} or None")
        self.render_mode = render_mode
        self.info_mode = check_info_mode(info_mode)
        self.config = TaskConfig.from_kwargs(config)
        self.task = FaultTask(self.config, 1)
        self.params = self.task.params
        self.observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, (N_OBS,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (6,), np.float32)
        self.metadata = dict(self.metadata, render_fps=round(self.config.control_hz))
        self._dash = Dashboard() if render_mode is not None else None

    @property
    def spec(self):
        return self._spec

    @spec.setter
    def spec(self, value) -> None:  # gym.make sets it: it reports the episode this env runs
        self._spec = truthful_spec(value, self.config.episode_steps)

    @property
    def dt(self) -> float:
        """Decision step, s."""
        return self.config.dt

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        old_rng, old_seed = self._np_random, self._np_random_seed
        # the batch's rule (checks.check_seeds): numpy's integers too, never a bool
        super().reset(seed=None if seed is None else check_count("seed", seed, 0))
        try:
            self.task.reset_many([(0, self.np_random, options)], restore_rngs=[] if old_rng is None else [old_rng])
        except BaseException:  # a failed reset leaves the env as it was, generator included
            self._np_random, self._np_random_seed = old_rng, old_seed
            raise
        if self._dash is not None:
            onsets = [f.onset_s for f in self.task.failures[0]]
            self._dash.reset(min(onsets) if onsets else None)
            self._record()
        return self.task.OBS[0].copy(), self._info()

    def step(self, action):
        a = check_action(action, (6,))
        self.task.step(a[None, :])
        if self._dash is not None:
            self._record()
        code = int(self.task.CODE[0])
        truncated = code == 0 and self.task.STEP[0] >= self.config.episode_steps
        return self.task.OBS[0].copy(), float(self.task.R[0]), code != 0, bool(truncated), self._info()

    def _info(self) -> dict[str, Any]:
        return self.task.info_one(0) if self.info_mode == "full" else self.task.info_flat_one(0)

    def _record(self) -> None:
        t = self.task
        assert self._dash is not None  # called only when rendering
        self._dash.record(
            float(t.T[0]),
            t.X[0],
            t.ACT[0],
            float(t.Y[0, Y.V]),
            float(t.Y[0, Y.alpha]),
            float(t.Y[0, Y.beta]),
            float(t.REF[0, 2]),
        )

    def render(self):
        if self._dash is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self.render_mode == "rgb_array":
            return self._dash.rgb_array()
        self._dash.show()
        return None

    def close(self) -> None:
        if self._dash is not None:
            self._dash.close()
