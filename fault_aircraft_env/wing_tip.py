"""A lost wing tip, from the vortex-lattice table ``data/wing_tip_loss.json``
(``scripts/wing_tip_table.py`` writes it, offline): what the fault table holds for a loss
(``failures.compile_failures``), read by ``damage.apply_damage``. A leaf module, so that the
failures and the damage models can both use it. Sources: docs/aircraft.md, "Wing tip loss".
"""

from __future__ import annotations

import json
import math
from importlib import resources

import numpy as np

from .params import AircraftParams

__all__ = ["AILERON_SPAN", "WING_MASS_FRACTION", "elliptic_tip", "tip_loss"]

#: the mass of both wings, their structure and fuel, as a share of the aircraft's, spread like
#: the elliptic chord: NASA's GTM T2 25 % wing-tip loss takes 1.4 % of the mass, and a quarter
#: of an elliptic semi-span holds 7.2 % of both wings' chord area
WING_MASS_FRACTION = 0.014 / 0.0717
#: inner and outer end of each aileron, as fractions of the semi-span (a transport's
#: outboard aileron; the single aileron channel moves both sides antisymmetrically)
AILERON_SPAN = (0.65, 0.95)


def _tip_table() -> dict[str, np.ndarray]:
    """The vortex-lattice table of a lost wing tip (``data/wing_tip_loss.json``, written by
    ``scripts/wing_tip_table.py``), by column."""
    doc = json.loads((resources.files("fault_aircraft_env") / "data" / "wing_tip_loss.json").read_text())
    return {k: np.array([r[k] for r in doc["rows"]]) for k in doc["rows"][0]}


_TIP_TABLE = _tip_table()


def tip_loss(f: float, params: AircraftParams) -> tuple[float, ...]:
    """What losing the outer ``f`` of one semi-span does, for the fault table (``failures``):
    the wing's lift lost, the rolling moment per unit of the damaged wing's lift coefficient
    (for a loss on the left; the kernel flips it for the right), the roll damping and the
    aileron's roll power lost (the vortex-lattice table, interpolated linearly in f), the mass
    lost as a share of the aircraft's, and the lost part's centroid: x (m, body axes from the
    c.g.) and abs(y) / (b/2). The mass is the wings' (``WING_MASS_FRACTION``) spread like the
    elliptic chord and centred at each station's mid-chord, a quarter chord behind the
    unswept quarter-chord line that runs through the c.g."""
    t = _TIP_TABLE
    fs = t["span_fraction"]
    look = [float(np.interp(f, fs, t[k])) for k in ("lift_lost", "roll_per_lift", "damping_lost", "aileron_lost")]
    share, eta_c, chord = elliptic_tip(f)
    c0 = 4.0 * params.S / (math.pi * params.b)  # the root chord of the elliptic wing of area S
    return (*look, WING_MASS_FRACTION * share, -0.25 * c0 * chord, eta_c)


def elliptic_tip(f: float) -> tuple[float, float, float]:
    """The outer ``f`` of one semi-span of an elliptic wing: its share of both wings' chord
    area (the strip model's lift lost), its centroid as a fraction of the semi-span, and its
    mean chord by area (int c^2 / int c) as a fraction of the root chord."""
    e0 = 1.0 - f
    s0 = math.sqrt(max(1.0 - e0 * e0, 0.0))
    area = 0.5 * (math.acos(e0) - e0 * s0)  # int_e0^1 sqrt(1 - e^2) de; pi/4 from 0
    if area <= 0.0:
        return 0.0, 1.0, 0.0
    return (
        area / (0.5 * math.pi),
        ((1.0 - e0 * e0) ** 1.5 / 3.0) / area,
        ((1.0 - e0) - (1.0 - e0**3) / 3.0) / area,
    )
