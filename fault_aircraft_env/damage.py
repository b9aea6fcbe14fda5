"""Damage: the aircraft itself changed, and nothing tells the controller.

:func:`apply_damage` writes the damaged aircraft's packed parameters at time t from the
intact ones and the fault table's damage columns (``failures.compile_failures``). It is
compiled and allocates nothing: ``simulate.advance`` calls it before each RK4 step of an
aircraft whose fault row holds damage, so the env, the batched env and ``simulate`` fly
the same damaged model, and :func:`damaged_params` hands trim and linearization the same
vector as an :class:`~fault_aircraft_env.params.AircraftParams`. ``dynamics.eom`` reads
the c.g. offset and the asymmetric rolling moment it writes.

The models, in the order they are applied (each acts on what the one before left):

1. vertical tail loss (fraction f): the fin's share of CYb, Cnb, Clb, CYr, Cnr, Clr
   goes with f, and f of the rudder derivatives; the fin's mass goes too;
2. wing tip loss (side s, span fraction f): strip theory over an elliptic loading;
3. icing (severity eta(t)): C -> (1 + eta k'_C) C (Bragg et al., AIAA 2000-0360);
4. c.g. shift (dx(t), dy(t)): added to the offset that 1 and 2 left;
5. effectiveness loss (surface, k): the surface's control derivatives times k.

Their equations, constants and sources: docs/aircraft.md, "Damage".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .checks import is_real
from .failures import F_CG0, F_EFF0, F_HAS_DAMAGE, F_ICE0, F_TIP0, F_VT0, compile_failures, parse_failures
from .jit import njit_noalloc
from .params import N_PACKED, P_CL_LIFT, P_DX_CG, P_DY_CG, P_FIN_LV, P_FIN_ZV, AircraftParams
from .params import ParamIndex as P

__all__ = [
    "AILERON_SPAN",
    "FIN_MASS_FRACTION",
    "ICING_FACTORS",
    "ICING_STALL_FACTOR",
    "WING_MASS_FRACTION",
    "apply_damage",
    "damaged_params",
    "fin_shares",
    "icing_stall_factor",
    "tip_loss_fractions",
]

#: Bragg et al.'s icing factors k'_C: each derivative C becomes (1 + eta k'_C) C. Chosen for
#: this transport after the trends of Bragg et al. (2000) and Ratvasky et al. (AIAA 2008-6204):
#: at eta = 0.2 (severe) lift slope and control power -10 %, static and dynamic stability
#: -10 % (pitch) and -5 % (lateral-directional), parasite drag doubled, induced drag +20 %.
ICING_FACTORS: dict[str, float] = {
    "CL0": -0.5,
    "CLa": -0.5,
    "CD0": 5.0,
    "K_polar": 1.0,
    "Cma": -0.5,
    "Cmad": -0.5,
    "Cmq": -0.5,
    "CLde": -0.5,
    "Cmde": -0.5,
    "CLih": -0.5,
    "Cmih": -0.5,
    "CYb": -0.25,
    "Clb": -0.25,
    "Cnb": -0.25,
    "Clp": -0.5,
    "Cnr": -0.25,
    "Clda": -0.5,
    "Cnda": -0.5,
    "CYdr": -0.25,
    "Cldr": -0.25,
    "Cndr": -0.25,
}
#: the stall angle of attack becomes (1 + eta ICING_STALL_FACTOR) alpha_stall: 14 deg -> 9.8 deg
#: at eta = 0.2, the 3-6 deg loss that leading-edge ice costs a transport wing (Ratvasky et al.)
ICING_STALL_FACTOR = -1.5
#: the fin and rudder's mass as a share of the aircraft's (Torenbeek's group weights: the
#: tail group is 2-3 % of a transport's take-off mass, the fin about 40 % of it)
FIN_MASS_FRACTION = 0.01
#: both wings' structural mass as a share of the aircraft's (Torenbeek: 9-12 % for transports),
#: spread along the span like the chord of an elliptic wing
WING_MASS_FRACTION = 0.10
#: inner and outer end of each aileron, as fractions of the semi-span (a transport's
#: outboard aileron; the single aileron channel moves both sides antisymmetrically)
AILERON_SPAN = (0.65, 0.95)

_ICE_IDX = np.array([int(P[k]) for k in ICING_FACTORS], dtype=np.int64)
_ICE_K = np.array(list(ICING_FACTORS.values()))
# control derivatives of each surface, in fault-table order (de, da, dr, ih)
_SURF_IDX = np.array(
    [
        [P.CLde, P.CDde, P.Cmde],
        [P.CYda, P.Clda, P.Cnda],
        [P.CYdr, P.Cldr, P.Cndr],
        [P.CLih, P.CDih, P.Cmih],
    ],
    dtype=np.int64,
)


@njit(cache=True, inline="always")
def _level(onset, growth, t):
    """0 before ``onset``, rising linearly to 1 over ``growth`` s (a step for growth 0)."""
    if t < onset:
        return 0.0
    if growth <= 0.0 or t >= onset + growth:
        return 1.0
    return (t - onset) / growth


@njit(cache=True)
def fin_shares(p):
    """The fin's contribution to (CYb, Cnb, Clb, CYr, Cnr, Clr), and its arm behind and above
    the c.g. over the span (lv/b, zv/b). The arm is the nominal aircraft's (``P_FIN_LV``,
    ``P_FIN_ZV``: the rudder's side force acts at the fin, so lv/b = -Cndr/CYdr and zv/b =
    Cldr/CYdr of the intact aircraft), not a perturbed aircraft's ratio, which scatter can
    stretch several times; the fin gives all of CYr (Roskam VI, CYr = -2 CYb_v lv/b), so
    CYb_v = -CYr b / (2 lv). The damping shares (Cnr, Clr) are capped at the whole derivative:
    the fin cannot remove more than there is."""
    if p[P.CYdr] == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    lv = p[P_FIN_LV]
    zv = p[P_FIN_ZV]
    cyb = -p[P.CYr] / (2.0 * lv) if lv != 0.0 else 0.0
    cnb = -cyb * lv
    clb = cyb * zv
    cyr = -2.0 * cyb * lv
    cnr = 2.0 * cyb * lv * lv
    clr = -2.0 * cyb * lv * zv
    if abs(cnr) > abs(p[P.Cnr]):
        cnr = p[P.Cnr]
    if abs(clr) > abs(p[P.Clr]):
        clr = p[P.Clr]
    return cyb, cnb, clb, cyr, cnr, clr, lv, zv


@njit(cache=True)
def tip_loss_fractions(f):
    """For the outer ``f`` of one semi-span lost, over an elliptic loading l ~ sqrt(1 - eta^2):
    (share of the whole wing's lift lost, the lost part's centroid as a fraction of the
    semi-span, share of the roll damping lost, share of the aileron power lost)."""
    e0 = 1.0 - f
    s0 = math.sqrt(max(1.0 - e0 * e0, 0.0))
    a = 0.5 * (math.acos(e0) - e0 * s0)  # int_e0^1 sqrt(1 - e^2) de; pi/4 from 0
    lift = a / (0.5 * math.pi)  # one side of two
    centroid = ((1.0 - e0 * e0) ** 1.5 / 3.0) / a if a > 0.0 else 1.0
    # int_e0^1 e^2 sqrt(1 - e^2) de = pi/16 - F(e0), F(e) = (asin e - e sqrt(1 - e^2)(1 - 2 e^2)) / 8
    c2 = math.pi / 16.0 - (math.asin(e0) - e0 * s0 * (1.0 - 2.0 * e0 * e0)) / 8.0
    damping = 0.5 * c2 / (math.pi / 16.0)
    lo, hi = AILERON_SPAN
    aileron = 0.5 * min(max(hi - max(e0, lo), 0.0), hi - lo) / (hi - lo)
    return lift, centroid, damping, aileron


@njit_noalloc
def apply_damage(p, fault, t, out):
    """``out`` = the aircraft ``p`` (packed) with the damage of fault row ``fault`` as it
    stands at time ``t`` (see the module docstring for the models and their order)."""
    for i in range(N_PACKED):
        out[i] = p[i]
    if fault[F_HAS_DAMAGE] == 0.0:
        return
    b = p[P.b]
    m0 = p[P.m]
    if t >= fault[F_VT0] and fault[F_VT0 + 1] > 0.0:
        f = fault[F_VT0 + 1]
        cyb, cnb, clb, cyr, cnr, clr, lv, zv = fin_shares(p)
        out[P.CYb] -= f * cyb
        out[P.Cnb] -= f * cnb
        out[P.Clb] -= f * clb
        out[P.CYr] -= f * cyr
        out[P.Cnr] -= f * cnr
        out[P.Clr] -= f * clr
        out[P.CYdr] *= 1.0 - f
        out[P.Cldr] *= 1.0 - f
        out[P.Cndr] *= 1.0 - f
        # the lost fin as a point mass at (-lv b, 0, -zv b) from the c.g.
        mf = f * FIN_MASS_FRACTION * m0
        xf = -lv * b
        zf = -zv * b
        out[P.m] -= mf
        out[P.Ixx] -= mf * zf * zf
        out[P.Iyy] -= mf * (xf * xf + zf * zf)
        out[P.Izz] -= mf * xf * xf
        out[P.Ixz] -= mf * xf * zf
        dx = -mf * xf / out[P.m]
        out[P.Iyy] -= out[P.m] * dx * dx
        out[P.Izz] -= out[P.m] * dx * dx
        out[P_DX_CG] += dx
    if t >= fault[F_TIP0] and fault[F_TIP0 + 2] > 0.0:
        side = fault[F_TIP0 + 1]
        lift, centroid, damping, aileron = tip_loss_fractions(fault[F_TIP0 + 2])
        out[P.CL0] *= 1.0 - lift
        out[P.CLa] *= 1.0 - lift
        # the lift the damaged side no longer carries, at the lost part's centroid: toward the
        # damaged side (left lost, side -1: negative, left wing down), per unit of the lift left
        out[P_CL_LIFT] += side * lift * 0.5 * centroid / (1.0 - lift)
        out[P.Clp] *= 1.0 - damping
        out[P.CYda] *= 1.0 - aileron
        out[P.Clda] *= 1.0 - aileron
        out[P.Cnda] *= 1.0 - aileron
        # the lost tip as a point mass at y = side centroid b/2 on the pitch axis (x = z = 0,
        # so no product of inertia appears), then the inertia about the new c.g.
        mt = WING_MASS_FRACTION * m0 * lift  # spread like the lift, both wings' mass loses the lift's share
        yt = side * centroid * 0.5 * b
        out[P.m] -= mt
        dy = -mt * yt / out[P.m]
        out[P.Ixx] -= mt * yt * yt + out[P.m] * dy * dy
        out[P.Izz] -= mt * yt * yt + out[P.m] * dy * dy
        out[P_DY_CG] += dy
    eta = fault[F_ICE0 + 2] * _level(fault[F_ICE0], fault[F_ICE0 + 1], t)
    if eta > 0.0:
        for k in range(_ICE_IDX.size):
            out[_ICE_IDX[k]] *= 1.0 + eta * _ICE_K[k]
        out[P.alpha_stall] *= icing_stall_factor(fault, t)
    lam = _level(fault[F_CG0], fault[F_CG0 + 1], t)
    if lam > 0.0:
        out[P_DX_CG] += lam * fault[F_CG0 + 2]
        out[P_DY_CG] += lam * fault[F_CG0 + 3]
    for s in range(4):
        if t >= fault[F_EFF0 + 2 * s]:
            k = fault[F_EFF0 + 2 * s + 1]
            for j in range(3):
                out[_SURF_IDX[s, j]] *= k


@njit(cache=True, inline="always")
def icing_stall_factor(fault, t):
    """The factor on the stall angle of attack at time ``t`` (1 without icing)."""
    return 1.0 + fault[F_ICE0 + 2] * _level(fault[F_ICE0], fault[F_ICE0 + 1], t) * ICING_STALL_FACTOR


@njit_noalloc
def damage_events(fault, lo, te, eps):
    """The first time in (lo, te - eps) where the damage steps or a ramp starts or ends,
    else ``te`` (``simulate.next_event`` splits an RK4 step there)."""
    if fault[F_HAS_DAMAGE] == 0.0:
        return te
    for on in (fault[F_VT0], fault[F_TIP0], fault[F_EFF0], fault[F_EFF0 + 2], fault[F_EFF0 + 4], fault[F_EFF0 + 6]):
        if lo < on < te - eps:
            te = on
    for c in (F_ICE0, F_CG0):
        on = fault[c]
        for tk in (on, on + max(fault[c + 1], 0.0)):
            if lo < tk < te - eps:
                te = tk
    return te


def damaged_params(params: AircraftParams, failures, t: float = math.inf) -> AircraftParams:
    """The aircraft with the damage among ``failures`` as it stands at time ``t`` (default:
    fully developed), for trim and linearization. The same compiled function the
    simulation calls makes it; without damage it is ``params`` itself."""
    if not is_real(t) or math.isnan(t):
        raise ValueError(f"t = {t!r}: allowed is a time in seconds (math.inf: fully developed)")
    failures = parse_failures(failures)
    fault = compile_failures(failures, params)
    if fault[F_HAS_DAMAGE] == 0.0:
        return params
    out = np.empty(N_PACKED)
    apply_damage(params.packed(), fault, float(t), out)
    return AircraftParams.from_packed(out, f"{params.name} (damaged)", params.source)


def main() -> int:
    """Print the figures docs/aircraft.md quotes for the damage models (``python -m
    fault_aircraft_env.damage``): the fin's shares, the tip-loss fractions, and each
    example damage's moment at the intact trim and its own trim."""
    from .dynamics import derivatives
    from .params import default_params
    from .trim import TrimError, trim_for_failures, trim_normal

    params = default_params()
    cyb, cnb, clb, cyr, cnr, clr, lv, zv = fin_shares(params.packed())
    print(f"fin: lv/b {lv:.3f} ({lv * params.b:.1f} m), zv/b {zv:.3f} ({zv * params.b:.1f} m)")
    print(f"fin shares: CYb {cyb:.3f} ({cyb / params.CYb:.0%} of CYb), Cnb {cnb:.3f}, Clb {clb:.3f}, CYr {cyr:.4f}, ")
    print(f"            Cnr {cnr:.4f} (uncapped {2.0 * cyb * lv * lv:.3f}, capped at the whole Cnr), Clr {clr:.4f}")
    print(f"fin share whose loss leaves Cnb = 0: {params.Cnb / cnb:.0%}")
    lift, centroid, damping, aileron = tip_loss_fractions(0.25)
    print(f"tip loss 0.25: lift {lift:.1%}, centroid {centroid:.2f}, roll damping {damping:.0%}, aileron {aileron:.0%}")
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
