"""``indi``: incremental nonlinear dynamic inversion on the body rates, with total-energy
control of speed and altitude.

Inner loop (Sieberling, Chu and Mulder, JGCD 33(6), 2010; Smeur, Chu and de Croon, JGCD
39(3), 2016; flown on the TU Delft Citation by Grondman et al., AIAA 2018-0385): the
angular acceleration is not modelled but measured, as the derivative of the body rates
through a second-order low-pass filter, and the effector positions pass the same filter
(synchronised filters), so that

    u_cmd = u_f + G^+ (nu - omega_dot_f),    nu = K_omega (omega_cmd - omega).

Only G, the control effectiveness d(p_dot, q_dot, r_dot)/du of the nominal model at the
pre-failure trim (``linearize``), scaled with dynamic pressure, is taken from the model: the
aerodynamic moments, the asymmetric thrust of a failed engine and whatever damage did are
all in the measured omega_dot_f. ``G^+`` is the weighted, redistributed pseudo-inverse of
``baselines.allocation`` onto the healthy effectors, within travel and the per-step rate
limits. While the rudder works, yaw is the rudder's; once it is detected jammed and both
engines run, the differential throttle (dT2 - dT1)/2 joins the allocation as a yaw
effector. The stabilizer is a trim surface held where the trim put it until the elevator is
detected jammed; then it is the only pitch effector, and INDI uses it as follows: its
increments are bounded per step by its 1 deg/s rate (0.05 deg a decision), the allocation
gives the shortfall to nothing else, and the pitch and energy-distribution gains of the
outer loops fall by ``GAINS["slow_pitch"]`` so that they ask no more of it than its rate can
give (the inner pitch-rate loop keeps its gain: the rate bound already limits it, and a
slower inner loop let the first pitch excursion after the jam grow).

Outer loops: attitude (bank and pitch errors to Euler-rate demands, turned into body-rate
demands with the Euler kinematics of a coordinated turn, plus sideslip feedback on yaw);
heading to bank (PI), banked through yaw and sideslip once the aileron is lost or saturated
(roll is then no allocated axis, as in ``sdre``); and total-energy control (TECS, Lambregts
1983) of speed and altitude: the throttles hold the specific total-energy rate
gamma + V_dot/g, the pitch its distribution (2 - w)(gamma) - w V_dot/g, both PI, from the
inertial flight-path angle and the slowly filtered airspeed. w is PX4's speed weight; at 0
(the default, height priority) the pitch flies the flight path and the throttles the speed:
with w = 1 (classical TECS) the pitch traded each gust's airspeed for altitude and stalled
the aircraft in severe turbulence. Every quantity comes from the observation; no gain depends
on the failure but the pitch and yaw loops' after an elevator or aileron jam.

``indi_prot`` adds an angle-of-attack limiter (``INDIProtectedPolicy``): in severe
turbulence at the slow starts of the hard envelope, holding altitude and airspeed through the
gusts pitched ``indi`` into the stall where the aircraft left at trim kept its margin
(``evaluate.py --without-failures``), so near the stall it gives up the tracking instead.

The filter and gain constants (``GAINS``) were tuned on the validation suites only
(``python scripts/tune_indi.py`` prints the grid).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from fault_aircraft_env.atmosphere import G0, isa_kernel
from fault_aircraft_env.linearize import linearize
from fault_aircraft_env.simulate import actuator_positions
from fault_aircraft_env.state import CONTROL_LABELS, X

from .allocation import redistributed_pseudo_inverse
from .base import ClassicalPolicy, Decoded, DecodedBatch, EpisodeContext

__all__ = [
    "GAINS",
    "PROTECTION",
    "REFERENCE_LABELS",
    "INDIPolicy",
    "INDIProtectedPolicy",
    "second_order_filter",
]

#: the constants of the design (rad, s, SI); see the module docstring for their roles
GAINS: dict[str, float] = {
    "filter_omega": 12.0,  # rad/s, natural frequency of the synchronised filters
    "filter_zeta": 0.8,
    "vdot_omega": 1.0,  # rad/s, the airspeed-rate filter's: slow, so TECS does not chase the gusts
    "k_rate_p": 3.0,  # 1/s, rate error to angular-acceleration demand, per axis
    "k_rate_q": 2.5,
    "k_rate_r": 1.5,
    "k_phi": 1.0,  # 1/s, bank error to bank-rate demand
    "k_theta": 1.2,  # 1/s
    "k_beta": 1.0,  # 1/s, sideslip to yaw-rate demand
    "k_roll_yaw": 0.05,  # 1/s, bank error to yaw-rate demand once the aileron is lost (roll through sideslip)
    "k_psi": 0.8,  # bank per heading error (rad/rad)
    "ki_psi": 0.04,  # 1/s
    "phi_max": math.radians(25.0),
    "k_h": 0.25,  # 1/s, altitude error to climb-rate demand
    "hdot_max": 8.0,  # m/s
    "k_v": 0.25,  # 1/s, airspeed error to acceleration demand
    "vdot_max": 1.5,  # m/s^2
    "k_tp": 3.0,  # total throttle per unit of specific energy-rate error
    "k_ti": 0.6,  # 1/s
    "k_ep": 1.0,  # pitch per unit of energy-distribution error (rad/rad)
    "speed_weight": 0.0,  # the kinetic energy's share of the distribution error, 0..2 (1: classical TECS)
    "k_ei": 0.25,  # 1/s
    "theta_range": math.radians(10.0),  # pitch demand within the trim's +- this
    "slow_pitch": 0.3,  # the pitch and energy-distribution gains times this once the stabilizer alone flies pitch
    "k_rate_q_slow": 2.5,  # 1/s, the pitch-rate gain then
    # alpha protection (``indi_prot``): the pitch-rate demand at most k_alpha (alpha_prot -
    # alpha), nose down beyond it; infinite, off, in ``indi``
    "alpha_prot": math.inf,  # rad, measured angle of attack where the limiter takes over
    "k_alpha": 2.0,  # 1/s
}
#: ``indi_prot``'s overrides of :data:`GAINS`, chosen on the validation suites
#: (``python scripts/tune_indi.py --grid protection``, docs/baselines.md)
PROTECTION: dict[str, float] = {"alpha_prot": math.radians(9.0), "k_alpha": 2.0}
# allocation weights: Bryson's allowed motion of each moment effector (de, da, dr, ih, the
# differential throttle), as the LQR's; the pseudo-inverse uses the cheap ones first
_ALLOWED = np.array([math.radians(3.0), math.radians(5.0), math.radians(5.0), math.radians(1.0), 0.1])
_MOMENT = (2, 3, 4, 5)  # de, da, dr, ih: the surfaces INDI allocates (then the differential throttle)
_N_FILT = 10  # p, q, r, the six effector positions, V
#: the references :meth:`INDIPolicy.set_reference` offsets, in order: the body-rate demands
#: p, q, r (rad/s), the bank demand (rad), and TECS's flight-path (rad) and acceleration
#: (m/s^2) demands
REFERENCE_LABELS = ("p_cmd", "q_cmd", "r_cmd", "phi_cmd", "gamma_cmd", "vdot_cmd")


def second_order_filter(omega: float, zeta: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd) of y'' = omega^2 (u - y) - 2 zeta omega y' with the input held over ``dt``:
    state [y, y'], so the filtered signal and its derivative come out together."""
    A = np.array([[0.0, 1.0], [-omega * omega, -2.0 * zeta * omega]])
    B = np.array([0.0, omega * omega])
    M = np.zeros((3, 3))
    M[:2, :2] = A
    M[:2, 2] = B
    E = expm(M * dt)
    return E[:2, :2], E[:2, 2]


class INDIPolicy(ClassicalPolicy):
    """``indi``: see the module docstring. ``gains`` overrides entries of :data:`GAINS`."""

    name = "indi"

    def __init__(self, config, params, gains: dict[str, float] | None = None):
        super().__init__(config, params)
        unknown = sorted(set(gains or {}) - set(GAINS))
        if unknown:
            raise ValueError(f"unknown INDI gain(s) {unknown}; allowed: {', '.join(GAINS)}")
        self.gains = GAINS | dict(gains or {})
        g = self.gains
        self._Ad, self._Bd = second_order_filter(g["filter_omega"], g["filter_zeta"], self.dt)
        Av, Bv = second_order_filter(g["vdot_omega"], g["filter_zeta"], self.dt)
        self._Ad = np.broadcast_to(self._Ad[:, :, None], (2, 2, _N_FILT)).copy()
        self._Bd = np.broadcast_to(self._Bd[:, None], (2, _N_FILT)).copy()
        self._Ad[:, :, -1], self._Bd[:, -1] = Av, Bv  # the airspeed's own, slower filter
        self._k_rate = np.array([g["k_rate_p"], g["k_rate_q"], g["k_rate_r"]])
        lo, hi = self.table[:, 0], self.table[:, 1]
        self._lo, self._hi = lo, hi
        self._step = self.table[:, 2] * self.dt  # the furthest an effector moves in a decision
        gain = np.ones(6) if config.ideal_actuators else 1.0 - np.exp(-self.dt / self.table[:, 3])
        # the command that moves an effector that far through its lag: the allocation's per-step bound
        self._reach = self._step / gain
        self._pending_ref: np.ndarray | None = None  # offsets for the next decision only

    def set_reference(self, offsets: np.ndarray) -> None:
        """Offset the references of the next decision, (n, 6) in SI units and radians, in the
        order of ``REFERENCE_LABELS``: added to the body-rate demands, and to the bank,
        flight-path and acceleration demands after their limits. They apply to one decision,
        then lapse, so that a caller that stops setting them gets INDI as it is."""
        off = np.asarray(offsets, dtype=np.float64)
        if off.ndim != 2 or off.shape[1] != len(REFERENCE_LABELS):
            raise ValueError(
                f"INDI reference offsets must be an (n_envs, {len(REFERENCE_LABELS)}) array "
                f"({', '.join(REFERENCE_LABELS)}); got shape {off.shape}"
            )
        if not np.isfinite(off).all():
            raise ValueError(f"INDI reference offsets must be finite; got {off[~np.isfinite(off)][:3].tolist()}")
        self._pending_ref = off.copy()

    def _resize(self, n: int) -> None:
        super()._resize(n)
        self._y = np.zeros((n, _N_FILT))  # filtered signals
        self._yd = np.zeros((n, _N_FILT))  # their derivatives
        self._G = np.zeros((n, 3, 5))  # effectiveness at the trim: p, q, r dot per de, da, dr, ih, differential
        self._qbar0 = np.ones(n)
        self._rho0 = np.ones(n)
        self._theta0 = np.zeros(n)
        self._z = np.zeros((n, 3))  # integrals: heading error, energy-rate error, distribution error
        self._act = np.zeros((n, 6))  # the onboard actuator model's effector positions
        self._ail_saturated = np.zeros(n, dtype=bool)  # the aileron at a travel limit at the last step

    # -- episode events ----------------------------------------------------------------------
    def on_start(self, ctx: EpisodeContext, d: Decoded) -> None:
        i = ctx.index
        tr = ctx.trim
        B = linearize(self.params, tr).B[3:6]  # rows p_dot, q_dot, r_dot per (dT1, dT2, de, da, dr, ih)
        self._G[i, :, :4] = B[:, list(_MOMENT)]
        self._G[i, :, 4] = B[:, 1] - B[:, 0]
        rho = isa_kernel(float(tr.x[X.h]))[2]
        self._rho0[i] = rho
        self._qbar0[i] = rho * float(np.dot(tr.x[:3], tr.x[:3]))
        self._theta0[i] = float(tr.x[X.theta])
        self._act[i] = d.positions
        self._ail_saturated[i] = False
        self._y[i] = self._signals_row(d)
        self._yd[i] = 0.0
        self._z[i] = 0.0

    def on_detection(self, ctx: EpisodeContext, d: Decoded, diag: dict) -> None:
        names = [CONTROL_LABELS[c] for c in np.flatnonzero(ctx.detected)]
        diag["indi"] = f"allocating without {', '.join(names)}"
        jammed = np.flatnonzero(ctx.detected[2:]) + 2
        self._act[ctx.index, jammed] = d.positions[jammed]  # a jammed surface's model holds where it is seen

    # -- the law -----------------------------------------------------------------------------------
    @staticmethod
    def _signals_row(d: Decoded) -> np.ndarray:
        """The filters' inputs at an episode's start, when the actuator model is where the
        effectors are seen: the rates, the six positions, the airspeed."""
        return np.concatenate([d.x[3:6], d.positions, [d.V]])

    def _integrators(self) -> np.ndarray:
        return np.clip(self._z / np.array([math.radians(20.0) * 10.0, 2.0, 2.0]), -1.0, 1.0)

    def command_batch(self, D: DecodedBatch) -> np.ndarray:
        g = self.gains
        n = D.x.shape[0]
        ref = self._take_reference(n)
        omega_dot_f, u_f, V_dot, V_f = self._filtered(D)
        x = D.x
        V = np.maximum(D.V, 1.0)
        elev_lost = self._det[:, 2]
        slow = np.where(elev_lost, g["slow_pitch"], 1.0)
        total, theta_c, z_dist = self._energy_loop(D, V, V_dot, V_f, ref, slow)
        omega_c = self._rate_demands(D, V, theta_c, z_dist, ref, slow)
        k_rate = np.repeat(self._k_rate[None, :], n, axis=0)
        k_rate[elev_lost, 1] = g["k_rate_q_slow"]
        nu = k_rate * (omega_c - x[:, 3:6])

        # the increment, allocated onto the healthy effectors within travel and rate
        rho = np.array([isa_kernel(float(h))[2] for h in x[:, X.h]])
        scale_aero = rho * V * V / self._qbar0
        scale_thrust = rho / self._rho0
        cmd = np.empty((n, 6))
        for i in range(n):
            cmd[i] = self._allocate(i, u_f[i], nu[i] - omega_dot_f[i], scale_aero[i], scale_thrust[i], total[i])
        self._advance_actuators(cmd)
        margin = np.radians(0.5)
        self._ail_saturated = (cmd[:, 3] <= self._lo[3] + margin) | (cmd[:, 3] >= self._hi[3] - margin)
        return cmd

    def _take_reference(self, n: int) -> np.ndarray:
        """This decision's reference offsets (:meth:`set_reference`; zeros where none were set)."""
        ref, self._pending_ref = self._pending_ref, None
        if ref is None:
            return np.zeros((n, len(REFERENCE_LABELS)))
        if ref.shape[0] != n:
            raise ValueError(f"INDI reference offsets for {ref.shape[0]} envs, observations for {n}")
        return ref

    def _filtered(self, D: DecodedBatch):
        """The synchronised filters stepped on: the angular accelerations, the effector
        positions, the airspeed's rate and the filtered airspeed."""
        s = np.concatenate([D.x[:, 3:6], self._act, D.V[:, None]], axis=1)
        y, yd = self._y, self._yd
        A, B = self._Ad, self._Bd
        y_new = A[0, 0] * y + A[0, 1] * yd + B[0] * s
        yd_new = A[1, 0] * y + A[1, 1] * yd + B[1] * s
        self._y, self._yd = y_new, yd_new
        return yd_new[:, 0:3], y_new[:, 3:9], yd_new[:, 9], y_new[:, 9]

    def _energy_loop(self, D: DecodedBatch, V, V_dot, V_f, ref, slow):
        """Total-energy control: the throttles hold the energy rate, the pitch its distribution.
        The collective throttle, the pitch demand, and the distribution integrator as it was."""
        g, dt = self.gains, self.dt
        gamma = np.arcsin(np.clip(D.h_dot / V, -1.0, 1.0))  # the inertial climb rate: gusts do not move it
        hdot_c = np.clip(-g["k_h"] * D.h_err, -g["hdot_max"], g["hdot_max"])
        gamma_c = np.arcsin(np.clip(hdot_c / V, -1.0, 1.0)) + ref[:, 4]
        # the airspeed error through the slow airspeed filter: a gust's airspeed is not an energy to trade
        V_err_f = V_f - (D.V - D.V_err)
        vdot_c = np.clip(-g["k_v"] * V_err_f, -g["vdot_max"], g["vdot_max"]) + ref[:, 5]
        e_tot = (gamma_c + vdot_c / G0) - (gamma + V_dot / G0)
        w = g["speed_weight"]  # 0: pitch flies the flight path alone, 1: classical TECS (PX4's SPDWEIGHT)
        e_dist = (2.0 - w) * (gamma_c - gamma) - w * (vdot_c - V_dot) / G0
        z = self._z
        z_dist = z[:, 2].copy()
        z[:, 1] = np.clip(z[:, 1] + e_tot * dt, -2.0, 2.0)
        z[:, 2] = np.clip(z[:, 2] + slow * e_dist * dt, -2.0, 2.0)
        total = self._trim_u[:, 0] + self._trim_u[:, 1] + g["k_tp"] * e_tot + g["k_ti"] * z[:, 1]
        theta_c = self._theta0 + np.clip(
            slow * g["k_ep"] * e_dist + g["k_ei"] * z[:, 2], -g["theta_range"], g["theta_range"]
        )
        return total, theta_c, z_dist

    def _rate_demands(self, D: DecodedBatch, V, theta_c, z_dist, ref, slow) -> np.ndarray:
        """Heading to bank (PI), then attitude to body-rate demands (coordinated-turn kinematics),
        with the alpha protection's pitch-rate bound."""
        g, dt, z, x = self.gains, self.dt, self._z, D.x
        phi, theta = x[:, X.phi], x[:, X.theta]
        sth, cth, sphi, cphi = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
        z[:, 0] = np.clip(z[:, 0] + D.psi_err * dt, -math.radians(20.0) * 10.0, math.radians(20.0) * 10.0)
        phi_c = np.clip(-g["k_psi"] * D.psi_err - g["ki_psi"] * z[:, 0], -g["phi_max"], g["phi_max"]) + ref[:, 3]
        phi_dot_c = g["k_phi"] * (phi_c - phi)
        theta_dot_c = slow * g["k_theta"] * (theta_c - theta)
        # alpha protection: the limiter's pitch-rate bound wins over the energy loop's demand, and
        # the distribution integrator holds meanwhile, so that the altitude it gives up does
        # not wind up into a pitch-up when the gust passes
        bound = g["k_alpha"] * (g["alpha_prot"] - D.alpha)
        limited = bound < theta_dot_c
        z[limited, 2] = z_dist[limited]
        theta_dot_c = np.where(limited, bound, theta_dot_c)
        psi_dot_c = G0 * np.tan(phi) / V
        # without the aileron, bank through yaw: yawing toward the bank demand makes a sideslip
        # whose dihedral effect (Clb < 0) rolls the aircraft that way
        ail_lost = self._det[:, 3] | self._ail_saturated
        yaw_fb = np.where(ail_lost, g["k_roll_yaw"] * (phi_c - phi), g["k_beta"] * D.beta)
        omega_c = np.stack(
            [
                phi_dot_c - sth * psi_dot_c,
                cphi * theta_dot_c + sphi * cth * psi_dot_c,
                cphi * cth * psi_dot_c - sphi * theta_dot_c + yaw_fb,
            ],
            axis=1,
        )
        return omega_c + ref[:, :3]

    def _advance_actuators(self, cmd: np.ndarray) -> None:
        """The onboard actuator model, one decision step on: the env's actuator law (travel,
        a first-order lag, the rate limit) driven by the commands. INDI takes its increments
        from it, not from the measured positions, whose per-episode bias (the hard suite's
        0.045 deg on the stabilizer) is as large as the stabilizer's reach in one step (0.05 deg)
        and made increments on the measurement drift the surface by the bias every step."""
        target = np.clip(cmd, self._lo, self._hi)
        new = np.empty(6)
        for i in range(cmd.shape[0]):  # the plant's own law, so that the model cannot drift from it
            actuator_positions(self._act[i], target[i], self.dt, self.table, self.config.ideal_actuators, new)
            surfaces_free = ~self._det[i, 2:]  # a jammed surface's model holds where it was seen
            self._act[i, :2] = new[:2]
            self._act[i, 2:] = np.where(surfaces_free, new[2:], self._act[i, 2:])

    def _allocate(self, i, u_f, demand, s_aero, s_thrust, total) -> np.ndarray:
        det = self._det[i]
        pos = self._act[i]
        cmd = pos.copy()
        # which moment effectors fly: the healthy surfaces (the stabilizer only without the
        # elevator), and the differential throttle once the rudder is jammed and both engines run
        use = np.array([not det[2], not det[3], not det[4], det[2] and not det[5], det[4] and not det[:2].any()])
        G = self._G[i].copy()
        G[:, :4] *= s_aero
        G[:, 4] *= s_thrust
        # the rudder is never asked for roll: its direct rolling moment is reversed by the
        # sideslip it makes (see below); what it does to roll is measured in omega_dot_f
        G[0, 2] = 0.0
        uf = np.append(u_f[list(_MOMENT)], 0.5 * (u_f[1] - u_f[0]))
        now = np.append(pos[list(_MOMENT)], 0.5 * (pos[1] - pos[0]))
        lo_t = np.append(self._lo[list(_MOMENT)], -0.5)
        hi_t = np.append(self._hi[list(_MOMENT)], 0.5)
        reach = np.append(self._reach[list(_MOMENT)], self._reach[0])
        lo = np.maximum(lo_t, now - reach) - uf
        hi = np.minimum(hi_t, now + reach) - uf
        lo, hi = np.minimum(lo, 0.0), np.maximum(hi, 0.0)  # an increment of 0 is always allowed
        k = np.flatnonzero(use)
        # the axes allocated: roll only while the aileron works. The rudder's direct rolling moment
        # (Cldr > 0) is reversed within a Dutch-roll period by the dihedral effect of the sideslip
        # it makes (``sdre.virtual_rows``); asked for roll, it would roll the aircraft the wrong way
        rows = [0, 1, 2] if not det[3] else [1, 2]
        out = uf.copy()
        if k.size:
            du, _ = redistributed_pseudo_inverse(G[np.ix_(rows, k)], demand[rows], lo[k], hi[k], 1.0 / _ALLOWED[k] ** 2)
            out[k] = uf[k] + du
        if not det[5] and not det[2]:
            out[3] = self._trim_u[i, 5]  # the stabilizer stays where the trim put it
        cmd[list(_MOMENT)] = out[:4]
        # throttles: the energy loop's total over the running engines, split by the yaw demand
        running = ~det[:2]
        diff = out[4] if use[4] else 0.0
        if running.all():
            cmd[0], cmd[1] = 0.5 * total - diff, 0.5 * total + diff
        else:
            cmd[:2] = np.where(running, total, 0.0)
        cmd[:2] = np.clip(cmd[:2], self._lo[:2], self._hi[:2])
        for c in np.flatnonzero(det[2:]) + 2:  # a jammed surface: command where it is
            cmd[c] = pos[c]
        return cmd


class INDIProtectedPolicy(INDIPolicy):
    """``indi_prot``: ``indi`` with an angle-of-attack limiter, the envelope protection of a
    fly-by-wire normal law. The pitch-rate demand of the attitude loop is bounded by
    ``k_alpha (alpha_prot - alpha)`` on the measured alpha (:data:`PROTECTION`), so that near
    the stall the aircraft gives up altitude and airspeed tracking rather than the stall
    margin; TECS's distribution integrator holds while the bound acts. Below the protection
    angle it is ``indi`` to the bit. ``gains`` overrides :data:`GAINS` and
    :data:`PROTECTION`."""

    name = "indi_prot"

    def __init__(self, config, params, gains: dict[str, float] | None = None):
        super().__init__(config, params, PROTECTION | dict(gains or {}))
