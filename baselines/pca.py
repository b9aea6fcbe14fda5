"""``pca``: propulsion-controlled aircraft, flying on the throttles alone.

After NASA Dryden's propulsion-controlled aircraft (Burcham, Maine, Fullerton and Webb,
"Development and Flight Evaluation of an Emergency Digital Flight Control System Using Only
Engine Thrust on an F-15 Airplane", NASA TP-3627, 1996; Burcham et al., NASA TM-1997-206217,
the MD-11): when no control surface answers (a total hydraulic loss, as United 232 and the
DHL A300 at Baghdad), collective thrust flies the flight path and differential thrust the
bank, and through it the heading. The surfaces are left where they are.

- **Flight path.** The flight-path angle command follows the altitude error with a time
  constant ``altitude_tau_s`` (limited to ``max_gamma_deg``); collective thrust tracks it
  with proportional and integral action and damps the phugoid with pitch-rate feedback
  (thrust below the c.g. pitches the nose up, so more thrust when the nose drops).
- **Bank and heading.** The bank command follows the heading error (limited to
  ``max_bank_deg``); differential thrust tracks it through the yaw it makes and the
  dihedral that turns the sideslip into roll, damped by roll and yaw rate.

Speed is not held: on the throttles alone the aircraft flies at the speed its frozen or
floating surfaces trim it to (NASA's PCA did the same). The gains were set on the
hydraulic-loss scenarios of ``scripts/pca_gains.py``, so that the flight path answers in
about 2 s, as the flight-tested system's did.
"""

from __future__ import annotations

import math

import numpy as np

from .base import ClassicalPolicy, Decoded, EpisodeContext

__all__ = ["PCAPolicy"]


class PCAPolicy(ClassicalPolicy):
    """``pca`` (see the module docstring): throttles only, surfaces held at the trim."""

    name = "pca"

    def __init__(
        self,
        config,
        params,
        k_gamma: float = 4.0,
        k_gamma_i: float = 0.5,
        k_q: float = 2.0,
        k_phi: float = 1.0,
        k_p: float = 0.5,
        k_r: float = 2.0,
        k_psi: float = 1.0,
        altitude_tau_s: float = 20.0,
        max_gamma_deg: float = 4.0,
        max_bank_deg: float = 15.0,
    ):
        super().__init__(config, params)
        gains = {
            "k_gamma": k_gamma,
            "k_gamma_i": k_gamma_i,
            "k_q": k_q,
            "k_phi": k_phi,
            "k_p": k_p,
            "k_r": k_r,
            "k_psi": k_psi,
            "altitude_tau_s": altitude_tau_s,
            "max_gamma_deg": max_gamma_deg,
            "max_bank_deg": max_bank_deg,
        }
        for key, v in gains.items():
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"pca: {key} = {v!r} must be a finite number >= 0")
        if altitude_tau_s <= 0:
            raise ValueError(f"pca: altitude_tau_s = {altitude_tau_s!r} must be > 0")
        self.gains = gains

    def on_start(self, ctx: EpisodeContext, d: Decoded) -> None:
        ctx.extra["gamma_int"] = 0.0

    def command(self, ctx: EpisodeContext, d: Decoded) -> np.ndarray:
        g = self.gains
        u = ctx.trim.u.copy()  # the surfaces keep the trim's commands (they no longer answer)
        gamma = math.asin(max(-1.0, min(1.0, d.h_dot / max(d.V, 1.0))))
        lim_g = math.radians(g["max_gamma_deg"])
        gamma_cmd = max(-lim_g, min(lim_g, -d.h_err / (g["altitude_tau_s"] * max(d.V, 1.0))))
        e = gamma_cmd - gamma
        ctx.extra["gamma_int"] = max(-0.5, min(0.5, ctx.extra["gamma_int"] + e * self.dt))
        q, p, r, phi = d.x[4], d.x[3], d.x[5], d.x[6]
        collective = 0.5 * (u[0] + u[1]) + g["k_gamma"] * e + g["k_gamma_i"] * ctx.extra["gamma_int"] - g["k_q"] * q
        lim_b = math.radians(g["max_bank_deg"])
        phi_cmd = max(-lim_b, min(lim_b, -g["k_psi"] * d.psi_err))
        # more thrust on the left engine yaws the nose right, and the sideslip rolls it right
        differential = g["k_phi"] * (phi_cmd - phi) - g["k_p"] * p - g["k_r"] * r
        u[0] = collective + 0.5 * differential
        u[1] = collective - 0.5 * differential
        return u
