"""Scenario replay: the training episodes an agent lost are posed again (``scenario_replay``).

The failures an agent still loses late in training are rare draws, so uniform sampling
seldom poses one of them again. After each
episode it lost that was recoverable (its post-failure trim exists, ``info["recoverable"]``),
the episode's scenario (failure and start, ``FaultAircraftVectorEnv.scenario``) joins a
buffer. When a sub-env begins an episode, its next one is chosen: with probability ``prob``
(while the buffer holds any), one of the buffer's scenarios drawn uniformly, queued for the
sub-env's autoreset (``FaultAircraftVectorEnv.queue_options``); else the env's own draw. A
replayed scenario the agent survives leaves the buffer. This is prioritized
level replay (Jiang, Grefenstette and Rocktäschel, "Prioritized Level Replay", ICML 2021) with
the simplest score there is, lost or not, on the scenarios the env's own generator drew.

Training only: validation and evaluation draw their suites as before. The logged episode
returns include the replays. A resumed run starts with an empty buffer.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

__all__ = ["ScenarioReplayVecEnv"]

CAPACITY = 1024  # scenarios held; the oldest leaves first (early-training losses are mostly long learned)


class ScenarioReplayVecEnv(VecEnvWrapper):
    """Around the training env (``FaultAircraftSB3VecEnv`` or a wrapper of it). ``prob`` in
    (0, 1] is the share of new episodes replayed while the buffer holds a scenario; ``seed``
    seeds the draws. ``stats()`` counts what it did."""

    def __init__(self, venv, prob: float, seed: int, capacity: int = CAPACITY):
        super().__init__(venv)
        if not 0.0 < prob <= 1.0:
            raise ValueError(f"scenario_replay = {prob!r}: allowed is a probability in (0, 1]")
        self.batch = venv.unwrapped.venv  # the FaultAircraftVectorEnv that resets the episodes
        self.prob = float(prob)
        self.capacity = int(capacity)
        self.rng = np.random.default_rng(seed)
        self.lost: OrderedDict[int, dict[str, Any]] = OrderedDict()  # id -> reset options
        self._next_id = 0
        n = self.num_envs
        self._current: list[dict[str, Any] | None] = [None] * n  # each sub-env's episode
        self._playing: list[int | None] = [None] * n  # the buffer id the episode replays, if it does
        self._queued: list[int | None] = [None] * n  # the buffer id queued for its next episode
        self.counts = {"episodes": 0, "replayed": 0, "lost_added": 0, "replays_survived": 0}

    def stats(self) -> dict[str, int]:
        """Episodes finished, of them replays, scenarios added to the buffer, replays survived
        (each leaving the buffer), and the scenarios the buffer holds now."""
        return dict(self.counts, held=len(self.lost))

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        for i in range(self.num_envs):
            self._started(i)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(actions)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            self._finished(int(i), infos[i])
            self._started(int(i))
        return obs, rewards, dones, infos

    def _finished(self, i: int, info: dict[str, Any]) -> None:
        self.counts["episodes"] += 1
        lost = "termination" in info and bool(info.get("recoverable", True))
        replayed = self._playing[i]
        if replayed is not None:
            self.counts["replayed"] += 1
            if not lost and self.lost.pop(replayed, None) is not None:
                self.counts["replays_survived"] += 1
        elif lost and self._current[i] is not None:
            self.lost[self._next_id] = self._current[i]
            self._next_id += 1
            self.counts["lost_added"] += 1
            if len(self.lost) > self.capacity:
                self.lost.popitem(last=False)

    def _started(self, i: int) -> None:
        """Sub-env i has begun an episode (the queued replay, if one was): note its scenario
        and choose the next one's."""
        self._current[i] = self.batch.scenario(i)
        self._playing[i] = self._queued[i]
        self._queued[i] = None
        if self.lost and self.rng.random() < self.prob:
            ids = list(self.lost)
            pick = ids[int(self.rng.integers(len(ids)))]
            self._queued[i] = pick
            self.batch.queue_options(i, self.lost[pick])
        else:
            self.batch.queue_options(i, None)
