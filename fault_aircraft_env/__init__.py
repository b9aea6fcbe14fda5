"""fault-aircraft-env: a Gymnasium benchmark for fault-tolerant flight control.

Importing this package registers ``FaultAircraft-v0``::

    import gymnasium as gym
    import fault_aircraft_env  # noqa: F401  (or gym.make("fault_aircraft_env:FaultAircraft-v0"))

    env = gym.make("FaultAircraft-v0")
    envs = gym.make_vec("FaultAircraft-v0", num_envs=64)  # natively batched
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from gymnasium.envs.registration import register, registry

try:
    __version__ = version("fault-aircraft-env")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0+unknown"

ENV_ID = "FaultAircraft-v0"
MAX_EPISODE_STEPS = 1200  # 60 s at 20 Hz; keep equal to TaskConfig's defaults

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="fault_aircraft_env.env:FaultAircraftEnv",
        vector_entry_point="fault_aircraft_env.vector_env:FaultAircraftVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS", "__version__"]
