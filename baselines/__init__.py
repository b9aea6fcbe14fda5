"""Classical reference controllers for FaultAircraft-v0, all behind SB3's ``predict`` protocol.

``make_policy(name, env)`` builds one by name; ``POLICIES`` lists them:

- ``none``: hold the pre-failure trim (the thesis' "without control");
- ``trim``: open-loop post-failure trim, ramped in over 5 s (thesis chapter 4);
- ``lqr``: switched LQR with integral action (thesis 5.2-5.3);
- ``lqr_soft_stab``: ``lqr`` with the stabilizer restrained after an elevator jam;
- ``sdre``: SDRE with redistributed pseudo-inverse control allocation (thesis chapter 6);
- ``indi``: incremental nonlinear dynamic inversion on the body rates with total-energy
  control of speed and altitude (Sieberling et al. 2010, Smeur et al. 2016);
- ``indi_prot``: ``indi`` with an angle-of-attack limiter (envelope protection);
- ``mpc``: linear MPC at the current trim with travel and rate limits as constraints,
  switched at detection as ``lqr`` (Maciejowski and Jones 2003);
- ``pca``: propulsion-controlled aircraft, throttles only (Burcham et al., NASA 1996-97):
  flight path from collective and bank from differential thrust;
- ``planner``: privileged MPPI on copies of the true aircraft around a true-model LQR, the
  benchmark's ceiling (``PRIVILEGED``; never ranked among deployable policies).

``RESIDUAL_BASES`` lists what a residual agent can correct: the policies with an integrator
state.
"""

from __future__ import annotations

from typing import Any

from .base import ClassicalPolicy, PolicyError
from .indi import INDIPolicy, INDIProtectedPolicy
from .lqr import LQRPolicy, SoftStabilizerLQRPolicy
from .mpc import MPCPolicy
from .open_loop import HoldTrimPolicy, OpenLoopTrimPolicy
from .pca import PCAPolicy
from .planner import PlannerPolicy
from .sdre import SDREPolicy

POLICIES: dict[str, type[ClassicalPolicy]] = {
    "none": HoldTrimPolicy,
    "trim": OpenLoopTrimPolicy,
    "lqr": LQRPolicy,
    "lqr_soft_stab": SoftStabilizerLQRPolicy,
    "sdre": SDREPolicy,
    "indi": INDIPolicy,
    "indi_prot": INDIProtectedPolicy,
    "mpc": MPCPolicy,
    "pca": PCAPolicy,
    "planner": PlannerPolicy,  # type: ignore[dict-item]  # privileged: it reads the plant
}

#: policies that know what no deployable controller may (the true state, failure and model)
PRIVILEGED = ("planner",)

#: the policies a residual agent can learn a correction to (they keep an error-integrator state)
RESIDUAL_BASES = ("lqr", "lqr_soft_stab", "sdre", "indi", "indi_prot", "mpc")

__all__ = [
    "POLICIES",
    "PRIVILEGED",
    "RESIDUAL_BASES",
    "ClassicalPolicy",
    "PolicyError",
    "make_policy",
]


def make_policy(name: str, env: Any, **kwargs: Any) -> ClassicalPolicy:
    """The classical policy ``name`` for ``env`` (a FaultAircraft-v0 env, batched env or
    SB3 adapter); ``kwargs`` go to its constructor."""
    cls = POLICIES.get(name)
    if cls is None:
        raise PolicyError(f"unknown policy {name!r}; available: {', '.join(sorted(POLICIES))}")
    return cls.for_env(env, **kwargs)
