"""Fly one policy through one scenario of a FaultAircraft env and record the history
(used by the tests, the figure script and the evaluator's plots)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["fly"]


def fly(env, policy, options: dict[str, Any] | None = None, seed: int = 0, max_steps: int | None = None) -> dict:
    """Run one episode; returns arrays ``t``, ``x`` (n, 12), ``u`` (n, 6), ``alpha``, ``beta``,
    ``airspeed``, ``reward`` and the last ``info`` (with ``termination`` if it ended early).
    Row 0 is the initial state."""
    obs, info = env.reset(seed=seed, options=options)
    rows = [(info["t"], info["state"], info["effectors"], info["alpha"], info["beta"], info["airspeed"], 0.0)]
    start = True
    n = max_steps if max_steps is not None else env.unwrapped.config.episode_steps
    for _ in range(n):
        action, _ = policy.predict(obs, episode_start=np.array([start]), deterministic=True)
        start = False
        obs, r, terminated, truncated, info = env.step(action)
        rows.append((info["t"], info["state"], info["effectors"], info["alpha"], info["beta"], info["airspeed"], r))
        if terminated or truncated:
            break
    t, x, u, a, b, V, r = zip(*rows, strict=True)
    return {
        "t": np.array(t),
        "x": np.array(x),
        "u": np.array(u),
        "alpha": np.array(a),
        "beta": np.array(b),
        "airspeed": np.array(V),
        "reward": np.array(r),
        "info": info,
    }
