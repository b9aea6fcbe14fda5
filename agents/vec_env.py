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

__all__ = ["ConcatVecEnv", "FaultAircraftSB3VecEnv", "make_sb3_vec_env"]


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


class ConcatVecEnv(VecEnv):
    """Several SB3 VecEnvs with the same spaces as one: sub-env ``i`` of the whole is the
    parts' sub-envs in order (a mixed training task: ``train.py --task mixed``). Each part
    keeps its own configuration, episode length and random streams; ``seed(s)`` seeds the
    parts' sub-envs ``s, s + 1, ...`` straight through, as one batch of their total size would be."""

    def __init__(self, parts: Sequence[VecEnv]):
        if len(parts) < 1:
            raise ValueError("ConcatVecEnv needs at least one part")
        first = parts[0]
        for part in parts[1:]:
            if part.observation_space != first.observation_space or part.action_space != first.action_space:
                raise ValueError(
                    f"the parts' spaces differ: {part.observation_space}, {part.action_space} against "
                    f"{first.observation_space}, {first.action_space}"
                )
        self.parts = list(parts)
        self._bounds = np.cumsum([0] + [p.num_envs for p in self.parts])
        self.render_mode = None
        super().__init__(int(self._bounds[-1]), first.observation_space, first.action_space)

    def seed(self, seed: int | None = None):
        if seed is None:
            return [s for p in self.parts for s in p.seed(None)]
        return [s for p, lo in zip(self.parts, self._bounds[:-1], strict=False) for s in p.seed(seed + int(lo))]

    def reset(self) -> np.ndarray:
        return np.concatenate([p.reset() for p in self.parts])

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        for p, lo, hi in zip(self.parts, self._bounds[:-1], self._bounds[1:], strict=False):
            p.step_async(actions[lo:hi])

    def step_wait(self):
        out = [p.step_wait() for p in self.parts]
        obs = np.concatenate([o[0] for o in out])
        rewards = np.concatenate([o[1] for o in out])
        dones = np.concatenate([o[2] for o in out])
        infos = [info for o in out for info in o[3]]
        return obs, rewards, dones, infos

    def close(self) -> None:
        for p in self.parts:
            p.close()

    def _split(self, indices) -> list[tuple[VecEnv, list[int]]]:
        """The parts and their own sub-env indices that ``indices`` (of the whole) name."""
        if indices is None:
            indices = range(self.num_envs)
        elif isinstance(indices, int):
            indices = [indices]
        out: list[tuple[VecEnv, list[int]]] = []
        for i in indices:
            if not 0 <= i < self.num_envs:
                raise IndexError(f"sub-env {i} of {self.num_envs}")
            k = int(np.searchsorted(self._bounds, i, side="right")) - 1
            if out and out[-1][0] is self.parts[k]:
                out[-1][1].append(i - int(self._bounds[k]))
            else:
                out.append((self.parts[k], [i - int(self._bounds[k])]))
        return out

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [v for p, idx in self._split(indices) for v in p.get_attr(attr_name, idx)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for p, idx in self._split(indices):
            p.set_attr(attr_name, value, idx)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [v for p, idx in self._split(indices) for v in p.env_method(method_name, *args, indices=idx, **kwargs)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [v for p, idx in self._split(indices) for v in p.env_is_wrapped(wrapper_class, idx)]

    def get_images(self):
        raise NotImplementedError("the batched env does not render")
