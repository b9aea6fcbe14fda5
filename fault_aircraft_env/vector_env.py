"""The natively batched ``FaultAircraft-v0``: N aircraft stepped by one compiled kernel.

``gymnasium.make_vec("FaultAircraft-v0", num_envs=N)`` builds it. Sub-env i draws its
random numbers from its own generator, seeded ``seed + i`` as Gymnasium's vector envs
do, so it equals N single envs with those seeds.

Autoreset follows Gymnasium 1.x's three modes (``autoreset_mode=``):

- ``NEXT_STEP`` (the default, as Gymnasium's): the step after a sub-env finishes resets
  it, returns its first observation with reward 0 and both flags False, and ignores its action;
- ``SAME_STEP``: a finished sub-env resets in the step that ends it; the observation is
  that of its new episode, its last observation and info are in ``info["final_obs"]`` and
  ``info["final_info"]`` (what SB3's adapter uses);
- ``DISABLED``: nothing resets by itself; ``reset(options={"reset_mask": mask})`` resets
  the chosen sub-envs. A finished sub-env is not stepped further: it keeps its last
  observation, returns reward 0, and its flags stay set.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .checks import check_count, check_seeds
from .env import check_action, check_info_mode, truthful_spec
from .physics import PHYSICS_VERSION
from .task import N_OBS, OBS_CLIP, FaultTask, TaskConfig, check_reset_options

__all__ = ["FaultAircraftVectorEnv"]


class FaultAircraftVectorEnv(VectorEnv):
    """N copies of ``FaultAircraftEnv`` in one batch (see its docstring for the task).

    ``reset(options=...)`` takes the single env's options, applied to every sub-env, or
    ``{"envs": [options_0, ..., options_{N-1}]}`` for one scenario per sub-env. Gymnasium's
    autoreset passes no options; :meth:`queue_options` gives one sub-env's next reset its
    options (a curriculum that poses scenarios again: its next episode), and :meth:`scenario` the
    options that pose a sub-env's episode again.

    Parameters
    ----------
    num_envs : int
        Number of aircraft.
    max_episode_steps : int or None
        Time limit in decision steps; the episode ends at the sooner of it and
        ``episode_s`` x ``control_hz`` (the default), as a single env inside a TimeLimit does.
        The registered ids set none, so ``gym.make_vec`` runs the episode ``episode_s`` asks for.
    render_mode : None
        The batched env does not render.
    autoreset_mode : AutoresetMode or str
        Gymnasium's ``NEXT_STEP`` (default), ``SAME_STEP`` or ``DISABLED``.
    info_mode : {"full", "flat"}
        "flat": numeric, stackable info for batched clients.
    **config
        The ``FaultAircraftEnv`` constructor arguments (``TaskConfig``'s fields).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": [], "physics_version": PHYSICS_VERSION}

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        info_mode: str = "full",
        **config: Any,
    ):
        self.info_mode = check_info_mode(info_mode)
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r} must be a positive integer")
        if render_mode is not None:
            raise ValueError("the batched env does not render; use FaultAircraftEnv(render_mode=...)")
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            allowed = ", ".join(f"{m.name} ({m.value!r})" for m in AutoresetMode)
            raise ValueError(f"autoreset_mode = {autoreset_mode!r}: allowed {allowed}") from None
        self.metadata = dict(self.metadata, autoreset_mode=self.autoreset_mode)
        self.config = TaskConfig.from_kwargs(config)
        self.num_envs = num_envs
        if max_episode_steps is not None:
            max_episode_steps = check_count("max_episode_steps", max_episode_steps)
        # the episode ends at episode_s, as the single env's own truncation does; a time limit
        # can only end it sooner, as the TimeLimit wrapper around a single env does
        self.max_episode_steps = min(self.config.episode_steps, int(max_episode_steps or self.config.episode_steps))
        self.task = FaultTask(self.config, num_envs)
        self.single_observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, (N_OBS,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (6,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = None
        self._rngs: list[np.random.Generator] = [seeding.np_random()[0] for _ in range(num_envs)]
        self._done = np.zeros(num_envs, dtype=bool)  # finished, awaiting (NEXT_STEP) or needing a reset
        self._queued: list[dict[str, Any] | None] = [None] * num_envs  # options of each one's next reset

    @property
    def spec(self):
        return self._spec

    @spec.setter
    def spec(self, value) -> None:  # gym.make_vec sets it: it reports the episode this env runs
        self._spec = truthful_spec(value, self.max_episode_steps)

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        n = self.num_envs
        seeds = check_seeds(seed, n)
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"reset options = {options!r} must be a dict (or None), got {type(options).__name__}")
        options = dict(options) if options else None
        mask = self._reset_mask(options)
        per_env = [
            given if given is not None else queued
            for given, queued in zip(self._per_env_options(options), self._queued, strict=True)
        ]
        old_rngs = list(self._rngs)
        rngs = [old_rngs[i] if s is None or not mask[i] else seeding.np_random(s)[0] for i, s in enumerate(seeds)]
        # all sub-envs or none: a failed reset leaves every sub-env (and generator) as it was
        which = np.flatnonzero(mask)
        self.task.reset_many([(int(i), rngs[i], per_env[i]) for i in which], restore_rngs=old_rngs)
        self._rngs = rngs
        self._done[which] = False
        for i in which:
            self._queued[i] = None
        return self.task.OBS.copy(), self._infos()

    def queue_options(self, i: int, options: dict[str, Any] | None) -> None:
        """Reset sub-env ``i`` with ``options`` (the single env's reset options) the next time
        it is reset without options of its own, an autoreset included; None takes them back.
        Checked here, so that a bad one is refused now and not inside a later ``step``."""
        i = self._index(i)
        if options is not None:
            check_reset_options(options, self.task.params)
            options = copy.deepcopy(options)
        self._queued[i] = options

    def scenario(self, i: int) -> dict[str, Any]:
        """The reset options that pose sub-env ``i``'s current episode again
        (``FaultTask.scenario``)."""
        return self.task.scenario(self._index(i))

    def _index(self, i: Any) -> int:
        return check_count("sub-env index", i, 0, self.num_envs - 1)

    def _autoreset(self, which: np.ndarray) -> None:
        self.task.reset_many([(i, self._rngs[i], self._queued[i]) for i in which])
        for i in which:
            self._queued[i] = None

    def _reset_mask(self, options: dict[str, Any] | None) -> np.ndarray:
        n = self.num_envs
        if options is None or "reset_mask" not in options:
            return np.ones(n, dtype=bool)
        mask = options.pop("reset_mask")
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,) or not mask.any():
            raise ValueError(f"options['reset_mask'] must be a boolean numpy array of shape ({n},) with a True entry")
        return mask

    def _per_env_options(self, options):
        n = self.num_envs
        if not options:
            return [None] * n
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict, got {type(options).__name__}")
        if "envs" in options:
            envs = options["envs"]
            if set(options) != {"envs"} or not isinstance(envs, list | tuple) or len(envs) != n:
                raise ValueError(f"options['envs'] must be the only key and a list of {n} per-env option dicts")
            return list(envs)
        return [options] * n

    def step(self, actions):
        a = check_action(actions, (self.num_envs, 6))
        task = self.task
        mode = self.autoreset_mode
        waiting = self._done.copy()  # NEXT_STEP: reset now; DISABLED: finished, left alone
        active = ~waiting if waiting.any() else None
        if active is None or active.any():
            task.step(a, active)
        obs = task.OBS.copy()
        rewards = task.R.copy()
        terminated = task.CODE != 0
        truncated = (task.STEP >= self.max_episode_steps) & ~terminated
        if waiting.any():
            rewards[waiting] = 0.0
            if mode == AutoresetMode.NEXT_STEP:
                restart = np.flatnonzero(waiting)
                self._autoreset(restart)
                obs[restart] = task.OBS[restart]
                terminated[restart] = truncated[restart] = False
        self._done = terminated | truncated
        infos = self._infos()
        if mode == AutoresetMode.SAME_STEP:
            done = np.flatnonzero(self._done)
            if done.size:
                final_obs = np.empty(self.num_envs, dtype=object)
                final_info: dict[str, Any] = {}
                for i in done:
                    final_obs[i] = obs[i].copy()
                    one = task.info_one(i) if self.info_mode == "full" else task.info_flat_one(i)
                    final_info = self._add_info(final_info, one, i)
                self._autoreset(done)
                obs[done] = task.OBS[done]
                mask = np.zeros(self.num_envs, dtype=bool)
                mask[done] = True
                infos["final_obs"], infos["_final_obs"] = final_obs, mask
                infos["final_info"], infos["_final_info"] = final_info, mask.copy()
                self._done[:] = False
        return obs, rewards, terminated, truncated, infos

    def _infos(self) -> dict[str, Any]:
        return self.task.info_batch() if self.info_mode == "full" else self.task.info_flat_batch()
