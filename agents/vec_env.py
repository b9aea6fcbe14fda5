"""SB3 ``VecEnv`` over the natively batched ``FaultAircraftVectorEnv``.

SB3 accepts only its own VecEnv; this adapter turns the Gymnasium VectorEnv's batched
step (in same-step autoreset mode, which SB3's conventions need) into SB3's conventions: ``reset()`` returns only the
observations, ``infos`` is a list of dicts, a finished sub-env's last observation is
``infos[i]["terminal_observation"]`` and a time-limit end sets ``"TimeLimit.truncated"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

import fault_aircraft_env  # registers the env
from fault_aircraft_env.vector_env import FaultAircraftVectorEnv

__all__ = ["FaultAircraftSB3VecEnv", "make_sb3_vec_env"]


class FaultAircraftSB3VecEnv(VecEnv):
    """Adapter; ``venv`` is a ``FaultAircraftVectorEnv`` (for example from ``gym.make_vec``)."""

    def __init__(self, venv: FaultAircraftVectorEnv):
        venv = getattr(venv, "unwrapped", venv)
        if not isinstance(venv, FaultAircraftVectorEnv):
            raise TypeError(f"expected a FaultAircraftVectorEnv, got {type(venv).__name__}")
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:  # SB3 reads final observations from the same step
            raise ValueError(f"SB3 needs autoreset_mode=SAME_STEP, got {venv.autoreset_mode}; make_sb3_vec_env sets it")
        self.venv = venv
        self.render_mode = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        opts = [o or None for o in self._options]
        options = None if all(o is None for o in opts) else {"envs": opts}
        obs, _ = self.venv.reset(seed=seeds, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            d = infos[i]
            d["terminal_observation"] = info["final_obs"][i]
            d["TimeLimit.truncated"] = bool(truncated[i])
            fi = info["final_info"]
            if "termination" in fi and fi.get("_termination", np.zeros(0, bool))[i]:
                d["termination"] = fi["termination"][i]
            d["recoverable"] = bool(fi["recoverable"][i])
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    # SB3 asks these of sub-envs; the batch has one configuration for all of them
    def _indices(self, indices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        if attr_name == "render_mode":
            return [None for _ in self._indices(indices)]
        value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        res = getattr(self.venv, method_name)(*args, **kwargs)
        return [res for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self):
        raise NotImplementedError("the batched env does not render")


def make_sb3_vec_env(
    n_envs: int, env_kwargs: dict[str, Any] | None = None, max_episode_steps: int | None = None
) -> FaultAircraftSB3VecEnv:
    """``fault_aircraft_env.make_vec(n_envs, ...)`` wrapped for SB3: its episodes are as long
    as ``episode_s`` says (``gym.make_vec`` alone would cut them at the registered 1200 steps)."""
    kw = dict(env_kwargs or {}) | {"autoreset_mode": AutoresetMode.SAME_STEP}
    if max_episode_steps is not None:
        kw["max_episode_steps"] = max_episode_steps
    return FaultAircraftSB3VecEnv(fault_aircraft_env.make_vec(n_envs, **kw))
