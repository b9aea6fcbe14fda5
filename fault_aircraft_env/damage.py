"""Damage: the aircraft itself changed, and nothing tells the controller.

:func:`apply_damage` writes the damaged aircraft's packed parameters at time t from the
intact ones and the fault table's damage columns (``failures.compile_failures``). It is
compiled and allocates nothing: ``simulate.advance`` calls it before each RK4 step of an
aircraft whose fault row holds damage, so the env, the batched env and ``simulate`` fly
the same damaged model, and :func:`damaged_params` hands trim and linearization the same
vector as an :class:`~fault_aircraft_env.params.AircraftParams`. ``dynamics.eom`` reads
the c.g. offset, the products of inertia and the asymmetric rolling moment it writes.

The models, in the order they are applied (each acts on what the one before left):

1. vertical tail loss (fraction f): the fin's share of CYb, Cnb, Clb, CYr, Cnr, Clr, CYp,
   Cnp goes with f, and f of the rudder derivatives; the fin's mass goes too (GTM T2);
2. wing tip loss (side s, span fraction f): a vortex-lattice table over this wing
   (``data/wing_tip_loss.json``, :func:`tip_loss`), the tip's mass after GTM T2;
3. icing (severity eta(t), location): C -> (1 + eta k'_C) C with the Twin Otter's published
   k' (Bragg et al., AIAA 2000-0360);
4. c.g. shift (dx(t), dy(t)): added to the offset that 1 and 2 left;
5. effectiveness loss (surface, k): the surface's control derivatives times k.

Their equations, constants and sources: docs/aircraft.md, "Damage".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .checks import is_real
from .failures import (
    F_CG0,
    F_EFF0,
    F_HAS_DAMAGE,
    F_ICE0,
    F_TIP0,
    F_VT0,
    ICING_LOCATIONS,
    compile_failures,
    parse_failures,
)
from .jit import njit_noalloc
from .params import N_PACKED, P_CL_LIFT, P_DX_CG, P_DY_CG, P_FIN_LV, P_FIN_ZV, P_IXY, P_IYZ, AircraftParams
from .params import ParamIndex as P
from .wing_tip import AILERON_SPAN, WING_MASS_FRACTION, tip_loss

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
    "tip_loss",
]

# The DHC-6 Twin Otter icing model of Bragg's Smart Icing Systems group (Pokhariyal and Merret,
# 2000, after Ratvasky and Ranaudo's flight tests, AIAA-93-0398), as it ships with FlightGear's
# UIUC models (FGDATA/fgdata, Aircraft-uiuc/TwinOtter{All,Wing,Tail}Ice/aircraft.dat): each
# derivative C becomes (1 + eta k'_C) C. Its body-axis kCZ_* factors are this model's lift
# derivatives' (CZ ~ -CL), kCXo its CD0's (CX0 = -CD0 at zero incidence). The lateral set is
# the same in all three files. Not in the set, so not iced here: CDde, CDih, the sideforce and
# yaw of the aileron (kCn_da = 0), CYp, CYr, Clr, Cnp (their k' are 0 in the files).
_TWIN_OTTER_LATERAL = {
    "CYb": -2.96296,
    "Clb": -1.48148,
    "Cnb": -2.96296,
    "Clp": -1.48148,
    "Cnr": -0.88889,
    "Clda": -1.48148,
    "CYdr": -1.18519,
    "Cldr": -1.18519,
    "Cndr": -1.18519,
}


def _twin_otter(kcxo, kcza, kczq, kczde, kcma, kcmq, kcmde, k_polar: float) -> dict[str, float]:
    return {
        "CD0": kcxo,  # kCXo
        "CLa": kcza,  # kCZ_a
        "CLq": kczq,  # kCZ_q
        "CLde": kczde,  # kCZ_de
        "Cma": kcma,  # kCm_a
        "Cmq": kcmq,  # kCm_q
        "Cmde": kcmde,  # kCm_de
        # the same tail surface as the elevator: the stabilizer takes the elevator's factors
        "CLih": kczde,
        "Cmih": kcmde,
        # the alpha-dot term is the tail's downwash lag, damped as Cmq is (the set has no alpha-dot term)
        "Cmad": kcmq,
        # the induced-drag factor from kCX_a2 and kCZ_a through the body-axis identity
        # CX_a2 = CLa - K CLa^2 of the Twin Otter's own data, evaluated at eta = 0.2
        "K_polar": k_polar,
        **_TWIN_OTTER_LATERAL,
    }


#: k'_C per icing location ("all", "wing", "tail": failures.ICING_LOCATIONS' order), from the
#: three published Twin Otter files (see above). CL0 and Cm0 have k' = 0 there (kCZo, kCmo).
ICING_FACTORS: dict[str, dict[str, float]] = {
    "all": _twin_otter(6.52696, -1.48148, -0.20741, -1.40741, -1.46667, -0.51852, -1.48148, 2.203),
    "wing": _twin_otter(2.64444, -0.83259, -0.20741, -0.33970, -0.28346, -0.51852, -0.26504, 0.584),
    "tail": _twin_otter(1.58844, -0.36593, -0.20741, -1.05556, -0.53244, -0.51852, -1.24756, 0.500),
}
#: the stall angle of attack becomes (1 + eta ICING_STALL_FACTOR) alpha_stall: 14 deg -> 9.8 deg
#: at eta = 0.2, the 3-6 deg that leading-edge ice costs a transport wing (Ratvasky, Barnhart and
#: Lee, AIAA 2008-6204); the Twin Otter set has no stall angle, so this factor is not from it.
#: Tail ice moves the tailplane's stall, not the wing's: "tail" keeps the clean wing's angle.
ICING_STALL_FACTOR = -1.5
#: the fin and rudder's mass as a share of the aircraft's: NASA's GTM T2 vertical-tail loss
#: (its whole fin: -2.3 % of the mass)
FIN_MASS_FRACTION = 0.023
_ICE_NAMES = tuple(ICING_FACTORS["all"])
_ICE_IDX = np.array([int(P[k]) for k in _ICE_NAMES], dtype=np.int64)
# one row per location, in failures.ICING_LOCATIONS' order
_ICE_K = np.array([[ICING_FACTORS[loc][k] for k in _ICE_NAMES] for loc in ICING_LOCATIONS])
_ICE_STALL = np.array([0.0 if loc == "tail" else 1.0 for loc in ICING_LOCATIONS])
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
    """The fin's contribution to (CYb, Cnb, Clb, CYr, Cnr, Clr, CYp, Cnp), and its arm behind
    and above the c.g. over the span (lv/b, zv/b). The arm is the nominal aircraft's
    (``P_FIN_LV``, ``P_FIN_ZV``: the rudder's side force acts at the fin, so lv/b = -Cndr/CYdr
    and zv/b = Cldr/CYdr of the intact aircraft), not a perturbed aircraft's ratio, which
    scatter can stretch several times; the fin gives all of CYr (Roskam VI, CYr = -2 CYb_v
    lv/b), so CYb_v = -CYr b / (2 lv). A roll rate p sideslips the fin by p zv / V, so CYp_v =
    2 CYb_v zv/b and Cnp_v = -2 CYb_v lv zv / b^2 (the wing's sidewash at the fin neglected).
    The shares of the derivatives the fin dominates (Cnr, Clr, CYp) are capped at the whole
    derivative: the fin cannot remove more than there is."""
    if p[P.CYdr] == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    lv = p[P_FIN_LV]
    zv = p[P_FIN_ZV]
    cyb = -p[P.CYr] / (2.0 * lv) if lv != 0.0 else 0.0
    cnb = -cyb * lv
    clb = cyb * zv
    cyr = -2.0 * cyb * lv
    cnr = 2.0 * cyb * lv * lv
    clr = -2.0 * cyb * lv * zv
    cyp = 2.0 * cyb * zv
    cnp = -2.0 * cyb * lv * zv
    if abs(cnr) > abs(p[P.Cnr]):
        cnr = p[P.Cnr]
    if abs(clr) > abs(p[P.Clr]):
        clr = p[P.Clr]
    if cyp * p[P.CYp] > 0.0 and abs(cyp) > abs(p[P.CYp]):
        cyp = p[P.CYp]
    return cyb, cnb, clb, cyr, cnr, clr, cyp, cnp, lv, zv


@njit(cache=True, inline="always")
def _less_inertia(out, mass, x, y, z):
    """The inertia tensor of ``out`` less that of a point mass at (x, y, z) (Ixy = int x y dm,
    as Ixz)."""
    out[P.Ixx] -= mass * (y * y + z * z)
    out[P.Iyy] -= mass * (x * x + z * z)
    out[P.Izz] -= mass * (x * x + y * y)
    out[P.Ixz] -= mass * x * z
    out[P_IXY] -= mass * x * y
    out[P_IYZ] -= mass * y * z


@njit(cache=True, inline="always")
def _remove_mass(out, mass, x, y, z):
    """Take a point mass at (x, y, z) from the c.g. off the aircraft ``out``: the mass, its
    inertia about the reference, then the c.g.'s move d and the parallel-axis terms about the
    new c.g. (the remaining mass at -d)."""
    out[P.m] -= mass
    _less_inertia(out, mass, x, y, z)
    m1 = out[P.m]
    dx = -mass * x / m1
    dy = -mass * y / m1
    dz = -mass * z / m1  # the vertical move is not carried as an offset (no data are given about z)
    _less_inertia(out, m1, dx, dy, dz)
    out[P_DX_CG] += dx
    out[P_DY_CG] += dy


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
        cyb, cnb, clb, cyr, cnr, clr, cyp, cnp, lv, zv = fin_shares(p)
        out[P.CYb] -= f * cyb
        out[P.Cnb] -= f * cnb
        out[P.Clb] -= f * clb
        out[P.CYr] -= f * cyr
        out[P.Cnr] -= f * cnr
        out[P.Clr] -= f * clr
        out[P.CYp] -= f * cyp
        out[P.Cnp] -= f * cnp
        out[P.CYdr] *= 1.0 - f
        out[P.Cldr] *= 1.0 - f
        out[P.Cndr] *= 1.0 - f
        # the lost fin as a point mass at its centre, (-lv b, 0, -zv b) from the c.g.
        _remove_mass(out, f * FIN_MASS_FRACTION * m0, -lv * b, 0.0, -zv * b)
    if t >= fault[F_TIP0] and fault[F_TIP0 + 2] > 0.0:
        side = fault[F_TIP0 + 1]
        lift = fault[F_TIP0 + 3]
        out[P.CL0] *= 1.0 - lift
        out[P.CLa] *= 1.0 - lift
        # the damaged wing's own rolling moment per unit of its lift (dynamics.eom multiplies
        # it by the wing's lift coefficient alone): a loss on the left rolls left
        out[P_CL_LIFT] -= side * fault[F_TIP0 + 4]
        out[P.Clp] *= 1.0 - fault[F_TIP0 + 5]
        aileron = fault[F_TIP0 + 6]
        out[P.CYda] *= 1.0 - aileron
        out[P.Clda] *= 1.0 - aileron
        out[P.Cnda] *= 1.0 - aileron
        _remove_mass(out, fault[F_TIP0 + 7] * m0, fault[F_TIP0 + 8], side * fault[F_TIP0 + 9] * 0.5 * b, 0.0)
    eta = fault[F_ICE0 + 2] * _level(fault[F_ICE0], fault[F_ICE0 + 1], t)
    if eta > 0.0:
        loc = int(fault[F_ICE0 + 3])
        for k in range(_ICE_IDX.size):
            out[_ICE_IDX[k]] *= 1.0 + eta * _ICE_K[loc, k]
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
    eta = fault[F_ICE0 + 2] * _level(fault[F_ICE0], fault[F_ICE0 + 1], t)
    return 1.0 + eta * _ICE_STALL[int(fault[F_ICE0 + 3])] * ICING_STALL_FACTOR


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
