"""The natively batched ``FaultAircraft-v0``: N aircraft stepped by one compiled kernel.

``gymnasium.make_vec("FaultAircraft-v0", num_envs=N)`` builds it. Sub-env i draws its
random numbers from its own generator, seeded ``seed + i`` as Gymnasium's vector envs
do, so it equals N single envs with those seeds. Autoreset is same-step: the
observation returned for a finished sub-env is that of its new episode, and its last
observation and info are in ``info["final_obs"]`` and ``info["final_info"]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .env import check_action
from .task import N_OBS, OBS_CLIP, REWARD_TERMS, TERMINATION_REASONS, FaultTask, TaskConfig

__all__ = ["FaultAircraftVectorEnv"]


class FaultAircraftVectorEnv(VectorEnv):
    """N copies of ``FaultAircraftEnv`` in one batch (see its docstring for the task).

    Parameters
    ----------
    num_envs : number of aircraft.
    max_episode_steps : time limit in decision steps (default: ``episode_s`` x ``control_hz``).
    **config : the ``FaultAircraftEnv`` constructor arguments.

    ``reset(options=...)`` takes the single env's options, applied to every sub-env, or
    ``{"envs": [options_0, ..., options_{N-1}]}`` for one scenario per sub-env.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self, num_envs: int = 1, max_episode_steps: int | None = None, render_mode: str | None = None, **config: Any
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r} must be a positive integer")
        if render_mode is not None:
            raise ValueError("the batched env does not render; use FaultAircraftEnv(render_mode=...)")
        self.config = TaskConfig.from_kwargs(config)
        self.num_envs = num_envs
        self.max_episode_steps = self.config.episode_steps if max_episode_steps is None else int(max_episode_steps)
        if self.max_episode_steps < 1:
            raise ValueError(f"max_episode_steps = {max_episode_steps!r} must be >= 1")
        self.task = FaultTask(self.config, num_envs)
        self.single_observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, (N_OBS,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (6,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = None
        self._rngs: list[np.random.Generator] = [seeding.np_random()[0] for _ in range(num_envs)]
        self._fail = np.empty(num_envs, dtype=object)

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        n = self.num_envs
        if seed is None:
            seeds: Sequence[int | None] = [None] * n
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed list has {len(seeds)} entries; need num_envs = {n}")
        per_env = self._per_env_options(options)
        old_rngs = list(self._rngs)
        rngs = [old_rngs[i] if s is None else seeding.np_random(s)[0] for i, s in enumerate(seeds)]
        # all sub-envs or none: a failed reset leaves every sub-env (and generator) as it was
        self.task.reset_many([(i, rngs[i], per_env[i]) for i in range(n)], restore_rngs=old_rngs)
        self._rngs = rngs
        for i in range(n):
            self._fail[i] = self.task.failure_specs[i]
        return self.task.OBS.copy(), self._infos()

    def _per_env_options(self, options):
        n = self.num_envs
        if options is None:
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
        task.step(a, self._rngs)
        obs = task.OBS.copy()
        rewards = task.R.copy()
        terminated = task.CODE != 0
        truncated = (task.steps >= self.max_episode_steps) & ~terminated
        infos = self._infos()
        done = np.flatnonzero(terminated | truncated)
        if done.size:
            final_obs = np.empty(self.num_envs, dtype=object)
            final_info: dict[str, Any] = {}
            for i in done:
                final_obs[i] = obs[i].copy()
                final_info = self._add_info(final_info, task.info_one(i), i)
                task.reset_one(i, self._rngs[i], None)
                self._fail[i] = task.failure_specs[i]
                obs[i] = task.OBS[i]
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[done] = True
            infos["final_obs"], infos["_final_obs"] = final_obs, mask
            infos["final_info"], infos["_final_info"] = final_info, mask.copy()
        return obs, rewards, terminated, truncated, infos

    def _infos(self) -> dict[str, Any]:
        t = self.task
        code = t.CODE
        term = np.array([TERMINATION_REASONS[c] for c in code], dtype=object) if code.any() else None
        infos: dict[str, Any] = {
            "t": t.T.copy(),
            "state": t.X.copy(),
            "effectors": t.ACT.copy(),
            "airspeed": t.Y[:, 2].copy(),
            "alpha": t.Y[:, 0].copy(),
            "beta": t.Y[:, 1].copy(),
            "nz": t.Y[:, 7].copy(),
            "failure": self._fail.copy(),
            "recoverable": t.recoverable.copy(),
            "reward_terms": {k: t.TERMS[:, j].copy() for j, k in enumerate(REWARD_TERMS)},
        }
        if term is not None:
            infos["termination"], infos["_termination"] = term, code != 0
        return infos
