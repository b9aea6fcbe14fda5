"""``none`` and ``trim``: the thesis' uncontrolled and open-loop post-failure trim policies
(thesis chapter 4)."""

from __future__ import annotations

import numpy as np

from fault_aircraft_env.trim import TrimError, trim_for_failures

from .base import ClassicalPolicy, Decoded, EpisodeContext

__all__ = ["HoldTrimPolicy", "OpenLoopTrimPolicy"]


class HoldTrimPolicy(ClassicalPolicy):
    """``none``: holds the pre-failure trim controls whatever happens (the thesis'
    "without control" runs). Reads only the first observation of each episode."""

    name = "none"

    def command(self, ctx: EpisodeContext, d: Decoded) -> np.ndarray:
        return ctx.trim.u


class OpenLoopTrimPolicy(ClassicalPolicy):
    """``trim``: on detection, solves the post-failure trim for the identified failure
    with the core's trim solver (nominal model, the rules of
    ``trim.post_failure_setup``) and ramps the controls linearly from the pre-failure
    trim to it over ``ramp_s`` (thesis: 5 s), open loop. If no trim exists it holds the
    pre-failure controls and says so in ``diagnostics[i]["trim"]``."""

    name = "trim"

    def __init__(self, config, params, ramp_s: float = 5.0):
        super().__init__(config, params)
        if not ramp_s >= 0:
            raise ValueError(f"ramp_s = {ramp_s!r} must be >= 0")
        self.ramp_s = float(ramp_s)

    def on_detection(self, ctx: EpisodeContext, d: Decoded, diag: dict) -> None:
        failures = self.identified_failures(ctx, d)
        try:
            post = trim_for_failures(self.params, ctx.condition, failures, ctx.trim.u)
        except TrimError as exc:
            diag["trim"] = f"no post-failure trim: {exc}"
            ctx.extra.pop("target", None)
            return
        diag["trim"] = "post-failure trim found"
        ctx.extra["start_u"] = self.command(ctx, d)
        ctx.extra["target"] = post.u
        ctx.extra["t0"] = ctx.t

    def command(self, ctx: EpisodeContext, d: Decoded) -> np.ndarray:
        target = ctx.extra.get("target")
        if target is None:
            return ctx.trim.u
        s = 1.0 if self.ramp_s == 0 else min(max((ctx.t - ctx.extra["t0"]) / self.ramp_s, 0.0), 1.0)
        return ctx.extra["start_u"] + s * (target - ctx.extra["start_u"])
