"""Print every figure docs/aircraft.md quotes for the damage models:
``python scripts/damage_figures.py``: the fin's shares, the tip-loss table's figures, the lost
masses and inertias, and each example damage's moment at the intact trim and its own trim.
(A script, not the package's: it trims, and the trim imports the damage models.)"""

from __future__ import annotations

import math

import numpy as np

from fault_aircraft_env.damage import damaged_params, fin_shares, tip_loss
from fault_aircraft_env.dynamics import derivatives
from fault_aircraft_env.params import default_params
from fault_aircraft_env.trim import TrimError, trim_for_failures, trim_normal


def main() -> int:
    params = default_params()
    cyb, cnb, clb, cyr, cnr, clr, cyp, cnp, lv, zv = fin_shares(params.packed())
    print(f"fin: lv/b {lv:.3f} ({lv * params.b:.1f} m), zv/b {zv:.3f} ({zv * params.b:.1f} m)")
    print(f"fin shares: CYb {cyb:.3f} ({cyb / params.CYb:.0%} of CYb), Cnb {cnb:.3f}, Clb {clb:.3f}, CYr {cyr:.4f}, ")
    print(f"            Cnr {cnr:.4f} (uncapped {2.0 * cyb * lv * lv:.3f}, capped at the whole Cnr), Clr {clr:.4f}")
    print(f"            CYp {cyp:.4f} (uncapped {2.0 * cyb * zv:.3f}, capped at the whole CYp), Cnp {cnp:+.4f}")
    print(f"fin share whose loss leaves Cnb = 0: {params.Cnb / cnb:.0%}")
    lift, roll, damping, aileron, mass, x_c, eta_c = tip_loss(0.25, params)
    print(
        f"tip loss 0.25: lift {lift:.1%}, Cl per wing CL {roll:+.4f}, roll damping {damping:.0%}, "
        f"aileron roll power {aileron:.0%}, mass {mass:.2%} at x {x_c:+.2f} m, eta {eta_c:.2f}"
    )
    fin = damaged_params(params, {"type": "vertical_tail_loss", "fraction": 1.0})
    tip = damaged_params(params, {"type": "wing_tip_loss", "side": "left", "span_fraction": 0.25})
    for name, d in (("whole fin", fin), ("left tip 0.25", tip)):
        print(
            f"{name}: mass {d.m / params.m - 1:+.2%}, Ixx {d.Ixx / params.Ixx - 1:+.1%}, "
            f"Iyy {d.Iyy / params.Iyy - 1:+.1%}, Izz {d.Izz / params.Izz - 1:+.1%}, Ixy {d.Ixy:+.0f} kg m^2"
        )
    tr = trim_normal(params)
    print(f"neutral point behind the c.g.: {-params.Cma / params.CLa * params.cbar:.2f} m")
    full_fin = damaged_params(params, {"type": "vertical_tail_loss", "fraction": 1.0})
    print(f"Cnb intact {params.Cnb:.3f}, without the fin {full_fin.Cnb:.3f}")
    iced = damaged_params(params, {"type": "icing", "eta": 0.2})
    stall, stall_iced = math.degrees(params.alpha_stall), math.degrees(iced.alpha_stall)
    print(f"icing eta 0.2: stall angle {stall:.1f} -> {stall_iced:.1f} deg, CD0 x {iced.CD0 / params.CD0:.2f}")

    def stiffness(p_):
        """d(qdot)/d(alpha) at the intact trim, s^-2."""
        x = tr.x.copy()
        V, a = math.hypot(x[0], x[2]), math.atan2(x[2], x[0])
        q = []
        for al in (a - 1e-4, a + 1e-4):
            xx = x.copy()
            xx[0], xx[2] = V * math.cos(al), V * math.sin(al)
            q.append(derivatives(xx, tr.u, p_)[4])
        return (q[1] - q[0]) / 2e-4

    aft = damaged_params(params, {"type": "cg_shift", "dx_m": -1.0})
    print(f"pitch stiffness d(qdot)/d(alpha): intact {stiffness(params):.2f}, c.g. 1 m aft {stiffness(aft):.2f} s^-2")
    examples = [
        {"type": "cg_shift", "dx_m": -1.0},
        {"type": "cg_shift", "dx_m": 0.0, "dy_m": 0.5},
        {"type": "wing_tip_loss", "side": "left", "span_fraction": 0.25},
        {"type": "vertical_tail_loss", "fraction": 1.0},
        {"type": "icing", "eta": 0.2},
        {"type": "effectiveness_loss", "surface": "elevator", "effectiveness": 0.3},
    ]
    print(f"{'damage':58s} {'pdot':>7s} {'qdot':>7s} {'rdot':>7s}   trim: {'dT':>5s} {'de':>6s} {'da':>6s} {'dr':>6s}")
    for spec in examples:
        d = damaged_params(params, spec)
        xd = np.asarray(derivatives(tr.x, tr.u, d))
        try:
            t2 = trim_for_failures(d, tr.condition, [], tr.u)
            v = t2.values
            trim = f"{(v['dT1'] + v['dT2']) / 2:5.3f} " + " ".join(
                f"{math.degrees(v[k]):6.2f}" for k in ("de", "da", "dr")
            )
        except TrimError as exc:  # the solver's reason is the figure
            trim = f"no trim with every surface free: {str(exc)[:40]}..."
        print(f"{str(spec)[:58]:58s} {xd[3]:7.3f} {xd[4]:7.3f} {xd[5]:7.3f}   {trim}")
    print("(p, q, r accelerations in rad/s^2 at the intact trim; trim angles in deg)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
