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

__all__ = ["PCAPolicy", "pca_throttles"]

#: the integral of the flight-path error is held within this, rad s (anti-windup)
GAMMA_INTEGRAL_LIMIT = 0.5


def pca_throttles(gains, u_trim, V, gamma, h_err, psi_err, p, q, r, phi, gamma_int, dt):
    """The PCA law for a batch (arrays, SI and rad): the two throttle commands (n, 2) and the
    flight-path error integrals after this step. ``u_trim`` (n, 6) is the trim the collective
    thrust starts from."""
    g = gains
    lim_g = math.radians(g["max_gamma_deg"])
    gamma_cmd = np.clip(-h_err / (g["altitude_tau_s"] * np.maximum(V, 1.0)), -lim_g, lim_g)
    e = gamma_cmd - gamma
    gamma_int = np.clip(gamma_int + e * dt, -GAMMA_INTEGRAL_LIMIT, GAMMA_INTEGRAL_LIMIT)
    collective = 0.5 * (u_trim[:, 0] + u_trim[:, 1]) + g["k_gamma"] * e + g["k_gamma_i"] * gamma_int - g["k_q"] * q
    lim_b = math.radians(g["max_bank_deg"])
    phi_cmd = np.clip(-g["k_psi"] * psi_err, -lim_b, lim_b)
    # more thrust on the left engine yaws the nose right, and the sideslip rolls it right
    differential = g["k_phi"] * (phi_cmd - phi) - g["k_p"] * p - g["k_r"] * r
    return np.stack([collective + 0.5 * differential, collective - 0.5 * differential], axis=1), gamma_int


class PCAPolicy(ClassicalPolicy):
    """``pca`` (see the module docstring): throttles only, surfaces held at the trim."""

    name = "pca"
    DEFAULT_GAINS: dict[str, float] = {
        "k_gamma": 4.0,
        "k_gamma_i": 0.5,
        "k_q": 2.0,
        "k_phi": 1.0,
        "k_p": 0.5,
        "k_r": 2.0,
        "k_psi": 1.0,
        "altitude_tau_s": 20.0,
        "max_gamma_deg": 4.0,
        "max_bank_deg": 15.0,
    }

    def __init__(self, config, params, **gains: float):
        super().__init__(config, params)
        unknown = sorted(set(gains) - set(self.DEFAULT_GAINS))
        if unknown:
            raise ValueError(f"pca: unknown gain(s) {unknown}; allowed: {', '.join(self.DEFAULT_GAINS)}")
        gains = self.DEFAULT_GAINS | gains
        for key, v in gains.items():
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"pca: {key} = {v!r} must be a finite number >= 0")
        if gains["altitude_tau_s"] <= 0:
            raise ValueError(f"pca: altitude_tau_s = {gains['altitude_tau_s']!r} must be > 0")
        self.gains = gains

    def on_start(self, ctx: EpisodeContext, d: Decoded) -> None:
        ctx.extra["gamma_int"] = 0.0

    def command(self, ctx: EpisodeContext, d: Decoded) -> np.ndarray:
        u = ctx.trim.u.copy()  # the surfaces keep the trim's commands (they no longer answer)
        gamma = math.asin(max(-1.0, min(1.0, d.h_dot / max(d.V, 1.0))))
        x = d.x
        thr, z = pca_throttles(
            self.gains,
            u[None],
            np.array([d.V]),
            np.array([gamma]),
            np.array([d.h_err]),
            np.array([d.psi_err]),
            x[3:4],
            x[4:5],
            x[5:6],
            x[6:7],
            np.array([ctx.extra["gamma_int"]]),
            self.dt,
        )
        ctx.extra["gamma_int"] = float(z[0])
        u[:2] = thr[0]
        return u
