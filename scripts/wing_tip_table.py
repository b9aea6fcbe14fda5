"""Write the wing-tip loss table the package reads: ``python scripts/wing_tip_table.py``.

A vortex-lattice computation (AeroSandbox's ``VortexLatticeMethod``) over this aircraft's
wing, intact and with the outer part of the left semi-span gone, gives for each span fraction
lost: the wing's lift-curve slope lost, the rolling moment per unit of the damaged wing's lift
coefficient, the roll damping lost, and the aileron's roll power lost. The wing is the data
file's (S, b) with an elliptic chord, unswept and untwisted: its drag polar's span efficiency
(0.91) says the loading is near elliptic, and the data give no sweep or taper. The ailerons
span ``damage.AILERON_SPAN`` of each semi-span; a deflection is a change of the sections'
incidence there (thin-aerofoil theory: the lift of a plain flap is its flap effectiveness times
the incidence change, the same on both sides, so it cancels in the shares computed here).

Offline: AeroSandbox is needed here only (``pip install aerosandbox``), never by the package,
which reads ``fault_aircraft_env/data/wing_tip_loss.json``. ``--check`` recomputes and compares
with the stored table instead of writing it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "fault_aircraft_env" / "data" / "wing_tip_loss.json"
SPAN_FRACTIONS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5)
ALPHA_DEG = 4.0  # a small angle: the computation is linear, so any would do
ROLL_RATE = 0.05  # rad/s, for the damping; p b / 2V = 0.0048 at the speed below
SPEED = 162.289  # m/s, the reference cruise (4000 m, Mach 0.5)
FLAP_DEG = 2.0  # the aileron's incidence change for its roll power
N_SPAN = 48  # vortex-lattice panels along a full semi-span (a cut one gets its share)
N_CHORD = 6


def elliptic_chord(eta: float, c0: float) -> float:
    # the chord vanishes at the tip; the last station keeps a sliver so panels stay well formed
    return c0 * math.sqrt(max(1.0 - eta * eta, 0.0025))


def semi_span(asb, side: int, tip_eta: float, c0: float, b: float, flap_rad: float = 0.0):
    """One semi-span from the root to ``tip_eta`` (a fraction of b/2), on the side ``side``
    (+1 right, -1 left), with the aileron band's incidence changed by ``flap_rad``."""
    from fault_aircraft_env.wing_tip import AILERON_SPAN

    lo, hi = AILERON_SPAN
    # cosine spacing toward the tip, and stations on both edges of the aileron band: a step
    # of incidence there, not a ramp across a panel
    etas = sorted(
        {0.0, tip_eta}
        | {e for e in tip_eta * (1.0 - np.cos(np.linspace(0.0, math.pi / 2.0, 14))) if e < tip_eta - 1e-6}
        | {e for edge in (lo, hi) for e in (edge - 1e-4, edge + 1e-4) if 0.0 < e < tip_eta - 1e-3}
    )
    xsecs = []
    for eta in etas:
        c = elliptic_chord(eta, c0)
        twist = math.degrees(flap_rad) if lo <= eta <= hi else 0.0
        xsecs.append(
            asb.WingXSec(
                xyz_le=[-0.25 * c, side * eta * b / 2.0, 0.0],  # the quarter-chord line straight: unswept
                chord=c,
                twist=side * twist,  # da > 0: right wing down, so trailing edge down on the left
                airfoil=asb.Airfoil("naca0012"),
            )
        )
    if side < 0:
        xsecs = xsecs[::-1]
    return asb.Wing(xsecs=xsecs, symmetric=False)


def coefficients(asb, tip_left: float, c0: float, b: float, S: float, **op) -> dict[str, float]:
    """CL and Cl of the wing with its left semi-span cut at ``tip_left``, about the intact
    reference (S, b): the reference the package's coefficients use."""
    flap = op.pop("flap_rad", 0.0)
    wings = [semi_span(asb, +1, 1.0, c0, b, -flap), semi_span(asb, -1, tip_left, c0, b, -flap)]
    plane = asb.Airplane(wings=wings, s_ref=S, c_ref=S / b, b_ref=b, xyz_ref=[0.0, 0.0, 0.0])
    point = asb.OperatingPoint(velocity=SPEED, **op)
    res = asb.VortexLatticeMethod(
        airplane=plane,
        op_point=point,
        spanwise_resolution=max(2, N_SPAN // 14),
        chordwise_resolution=N_CHORD,
        verbose=False,
    ).run()
    return {"CL": float(res["CL"]), "Cl": float(res["Cl"])}


def table() -> dict:
    import aerosandbox as asb

    from fault_aircraft_env.params import default_params
    from fault_aircraft_env.wing_tip import elliptic_tip

    p = default_params()
    S, b = p.S, p.b
    c0 = 4.0 * S / (math.pi * b)  # the elliptic chord of area S over span b
    rows = []
    intact = None
    for f in SPAN_FRACTIONS:
        tip = 1.0 - f
        lift = coefficients(asb, tip, c0, b, S, alpha=ALPHA_DEG)
        rate = coefficients(asb, tip, c0, b, S, alpha=0.0, p=ROLL_RATE)
        flap = coefficients(asb, tip, c0, b, S, alpha=0.0, flap_rad=math.radians(FLAP_DEG))
        clp = rate["Cl"] / (ROLL_RATE * b / (2.0 * SPEED))
        clda = flap["Cl"] / math.radians(FLAP_DEG)
        if intact is None:
            intact = {"CL": lift["CL"], "Clp": clp, "Clda": clda}
            # nothing lost is no change, exactly: the lattice's round-off is no rolling moment
            rows.append(
                {
                    "span_fraction": 0.0,
                    "lift_lost": 0.0,
                    "roll_per_lift": 0.0,
                    "damping_lost": 0.0,
                    "aileron_lost": 0.0,
                    "strip_lift_lost": 0.0,
                }
            )
            continue
        rows.append(
            {
                "span_fraction": f,
                "lift_lost": 1.0 - lift["CL"] / intact["CL"],
                # the damaged wing's own rolling moment at zero roll rate, per unit of its lift;
                # a loss on the left rolls left (negative)
                "roll_per_lift": lift["Cl"] / lift["CL"],
                "damping_lost": 1.0 - clp / intact["Clp"],
                "aileron_lost": 1.0 - clda / intact["Clda"],
                "strip_lift_lost": elliptic_tip(f)[0],
            }
        )
    return {
        "source": "scripts/wing_tip_table.py (AeroSandbox VortexLatticeMethod, aerosandbox "
        f"{asb.__version__}): elliptic chord, S = {S} m^2, b = {b} m, unswept, NACA 0012 sections, "
        f"{N_CHORD} chordwise panels, alpha {ALPHA_DEG} deg, the left semi-span cut",
        "intact": {"CLa_per_rad": intact["CL"] / math.radians(ALPHA_DEG), "Clp": intact["Clp"], "Clda": intact["Clda"]},
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with the stored table instead of writing it")
    args = ap.parse_args(argv)
    try:
        doc = table()
    except ImportError as exc:
        print(f"wing_tip_table.py: needs AeroSandbox (pip install aerosandbox): {exc}", file=sys.stderr)
        return 2
    for r in doc["rows"]:
        print(
            f"f = {r['span_fraction']:.2f}: lift {100 * r['lift_lost']:5.1f} % "
            f"(strip {100 * r['strip_lift_lost']:4.1f} %), "
            f"Cl/CL {r['roll_per_lift']:+.4f}, damping {100 * r['damping_lost']:5.1f} %, "
            f"aileron {100 * r['aileron_lost']:5.1f} %"
        )
    if args.check:
        stored = json.loads(OUT.read_text())
        worst = max(
            abs(a[k] - b_[k])
            for a, b_ in zip(stored["rows"], doc["rows"], strict=True)
            for k in a
            if k != "span_fraction"
        )
        print(f"largest difference from {OUT.relative_to(ROOT)}: {worst:.2e}")
        return 0 if worst < 1e-6 else 1
    OUT.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
