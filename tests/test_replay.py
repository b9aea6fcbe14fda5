"""Scenario replay (agents/replay.py): lost recoverable scenarios are posed again until survived."""

import numpy as np
import pytest

from fault_aircraft_env.agents.replay import ScenarioReplayVecEnv
from fault_aircraft_env.agents.vec_env import make_sb3_vec_env

# full rudder ends every episode at a limit (load factor, stall) within a few seconds; zero holds the trim
# for the 10 s episodes (failures begin at 5-15 s)
CRASH, HOLD = np.zeros((2, 6), np.float32), np.zeros((2, 6), np.float32)
CRASH[:, 2] = 1.0


def _steps(env, action, n):
    """n steps; the scenario each episode began with, whether a replay, and how it ended."""
    episodes = []
    for _ in range(n):
        env.step_async(action)
        _, _, dones, infos = env.step_wait()
        for i in np.flatnonzero(dones):
            episodes.append(infos[i])
    return episodes


def test_lost_scenarios_are_replayed_until_survived():
    env = ScenarioReplayVecEnv(make_sb3_vec_env(2, {"episode_s": 10.0}), prob=1.0, seed=0)
    env.seed(5)
    env.reset()
    drawn = [env.batch.scenario(i) for i in range(2)]
    lost = _steps(env, CRASH, 120)
    assert lost and all("termination" in d and d["recoverable"] for d in lost)
    s = env.stats()
    # every episode is lost; after each sub-env's first two (their next is chosen when one
    # begins, and the first began with the buffer empty) each one is a replay
    assert s["episodes"] == len(lost) and s["replays_survived"] == 0
    assert s["lost_added"] == 4 and s["replayed"] == s["episodes"] - 4 > 0
    assert drawn[0] in env.lost.values() and drawn[1] in env.lost.values()
    for i in range(2):  # a replay is one of the buffer's scenarios, and the sub-env flies it
        assert env._current[i] in env.lost.values()
    held = _steps(env, HOLD, 1200)
    s = env.stats()
    # those that holding the trim survives left the buffer, each once; those it loses stay
    assert s["replays_survived"] >= 3 and s["held"] == 4 - s["replays_survived"], s
    assert sum("termination" not in d for d in held) >= s["replays_survived"]


def test_a_survived_drawn_scenario_is_not_held_and_the_buffer_is_bounded():
    env = ScenarioReplayVecEnv(make_sb3_vec_env(2, {"episode_s": 10.0}), prob=0.5, seed=0, capacity=3)
    env.seed(5)
    env.reset()
    flown = _steps(env, HOLD, 400)
    lost = sum("termination" in d and d["recoverable"] for d in flown)
    assert len(flown) > lost and env.stats()["lost_added"] == env.stats()["held"] == lost
    _steps(env, CRASH, 200)
    s = env.stats()
    assert s["lost_added"] > 3 and s["held"] == 3


@pytest.mark.parametrize("prob", [0.0, 1.5, -0.1])
def test_the_replay_share_must_be_a_probability(prob):
    with pytest.raises(ValueError, match=r"scenario_replay = .*: allowed is a probability in \(0, 1\]"):
        ScenarioReplayVecEnv(make_sb3_vec_env(1, {}), prob=prob, seed=0)
