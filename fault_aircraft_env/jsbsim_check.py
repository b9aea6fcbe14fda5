"""Cross-check against JSBSim: ``python -m fault_aircraft_env.jsbsim_check --out DIR --json FILE``.

The aircraft is written as a JSBSim model generated from the aircraft data file (so the
two never drift apart): the same mass and inertia, the same aerodynamic build-up from
the same derivatives as JSBSim functions (forces in body axes, exactly the model's
CL/CD/CY and Cl/Cm/Cn, with alpha-dot and rate terms), both engines as external forces
with the same positions, toe-in and sigma-scaled thrust, and the windmilling drag of a
failed engine as an external force driven by a property.

JSBSim flies a round, rotating earth with its own atmosphere and integrator. Where it
allows, that is reduced: a planet of 1e10 m radius that does not rotate, with GM set so
that gravity at the trim altitude is 9.80665 m/s^2 (near flat earth, constant gravity),
the start altitude converted so JSBSim's geopotential altitude equals ours, and a
1/200 s step. What remains is JSBSim's own integrator (Adams-Bashforth) and its
computation of alpha-dot from successive states.

Identical open-loop inputs fly from the same trimmed state (4000 m, Mach 0.5) in both
simulators for 40 s (the rudder step 30 s): elevator, aileron and rudder doublets, a left engine loss with the
5 s ramp, and a rudder step to 2 deg.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .atomic import atomic_save, atomic_write_json
from .failures import engine_state, parse_failures
from .params import AircraftParams, default_params
from .simulate import compile_failures, simulate
from .trim import trim_normal

__all__ = ["MANEUVERS", "compare", "jsbsim_model_xml", "main", "run_jsbsim", "run_ours"]

FT = 0.3048
LBF = 4.4482216152605
SLUG = 14.593902937206
R_EARTH_GEOPOT = 6356766.0  # m, JSBSim's geometric <-> geopotential radius
PLANET_R = 1.0e10  # m
DT_JSBSIM = 1.0 / 200.0

_INPUTS = (
    "fcs/dT1",
    "fcs/dT2",
    "fcs/de-rad",
    "fcs/da-rad",
    "fcs/dr-rad",
    "fcs/ih-rad",
    "fcs/k1",
    "fcs/k2",
    "fcs/w1",
    "fcs/w2",
)


def _deg(x: float) -> float:
    return math.radians(x)


def _doublet(channel: int, amp: float, t0: float = 2.0, width: float = 1.0):
    def du(t: float) -> np.ndarray:
        d = np.zeros(6)
        if t0 <= t < t0 + width:
            d[channel] = amp
        elif t0 + width <= t < t0 + 2 * width:
            d[channel] = -amp
        return d

    return du


def _step(channel: int, amp: float, t0: float = 2.0):
    def du(t: float) -> np.ndarray:
        d = np.zeros(6)
        if t >= t0:
            d[channel] = amp
        return d

    return du


# name -> (control offset from trim as a function of t, failure spec, duration s). The
# rudder step stops at 30 s: uncontrolled, the aircraft reaches the ground ~35 s after it.
MANEUVERS: dict[str, tuple[Callable[[float], np.ndarray], dict | None, float]] = {
    "elevator_doublet": (_doublet(2, _deg(2.0)), None, 40.0),
    "aileron_doublet": (_doublet(3, _deg(5.0)), None, 40.0),
    "rudder_doublet": (_doublet(4, _deg(3.0)), None, 40.0),
    "left_engine_loss": (
        lambda t: np.zeros(6),
        {"type": "engine_out", "engine": 1, "onset_s": 2.0, "ramp_s": 5.0},
        40.0,
    ),
    "rudder_step_2deg": (_step(4, _deg(2.0)), None, 30.0),
}


def _fn(expr: str) -> str:
    return f"<function>{expr}</function>"


def _prod(*items: str) -> str:
    return "<product>" + "".join(items) + "</product>"


def _p(name: str) -> str:
    return f"<property>{name}</property>"


def _v(x: float) -> str:
    return f"<value>{x!r}</value>"


def _sum(*items: str) -> str:
    return "<sum>" + "".join(items) + "</sum>"


def _aero_axes(p: AircraftParams) -> str:
    """The aerodynamics of ``p`` as JSBSim functions: the six axes' forces and moments."""
    a, b, alpha, beta = _p("aero/qbar-psf"), _p("metrics/Sw-sqft"), _p("aero/alpha-rad"), _p("aero/beta-rad")
    qS = a + b
    c2v, b2v = _p("aero/ci2vel"), _p("aero/bi2vel")
    pr, qr, rr = _p("velocities/p-aero-rad_sec"), _p("velocities/q-aero-rad_sec"), _p("velocities/r-aero-rad_sec")
    de, da, dr, ih = (_p(f"fcs/{n}-rad") for n in ("de", "da", "dr", "ih"))
    ad = _p("aero/alphadot-rad_sec")
    CL = _sum(
        _v(p.CL0),
        _prod(_v(p.CLa), alpha),
        _prod(_v(p.CLde), de),
        _prod(_v(p.CLih), ih),
        _prod(c2v, _sum(_prod(_v(p.CLq), qr), _prod(_v(p.CLad), ad))),
    )
    CD = _sum(_v(p.CD0), _prod(_v(p.K_polar), CL, CL))
    sa, ca = f"<sin>{alpha}</sin>", f"<cos>{alpha}</cos>"

    def lat(C: str) -> str:
        g = lambda k: getattr(p, C + k)  # noqa: E731
        return _sum(
            _prod(_v(g("b")), beta),
            _prod(_v(g("da")), da),
            _prod(_v(g("dr")), dr),
            _prod(b2v, _sum(_prod(_v(g("p")), pr), _prod(_v(g("r")), rr))),
        )

    Cm = _sum(
        _v(p.Cm0),
        _prod(_v(p.Cma), alpha),
        _prod(_v(p.Cmde), de),
        _prod(_v(p.Cmih), ih),
        _prod(c2v, _sum(_prod(_v(p.Cmq), qr), _prod(_v(p.Cmad), ad))),
    )
    bw, cw = _p("metrics/bw-ft"), _p("metrics/cbarw-ft")
    Fx = _prod(qS, _sum(_prod(CL, sa), _prod(_v(-1.0), CD, ca)))
    Fz = _prod(qS, _v(-1.0), _sum(_prod(CL, ca), _prod(CD, sa)))
    axes = {
        "X": Fx,
        "Y": _prod(qS, lat("CY")),
        "Z": Fz,
        "ROLL": _prod(qS, bw, lat("Cl")),
        "PITCH": _prod(qS, cw, Cm),
        "YAW": _prod(qS, bw, lat("Cn")),
    }
    return "".join(f'<axis name="{k}">{_fn(v)}</axis>' for k, v in axes.items())


def _engine_forces(p: AircraftParams) -> str:
    """Each engine's thrust and windmilling drag as external forces at the engine."""
    ex = math.cos(p.iT) * math.cos(p.toe_in)
    ey = math.cos(p.iT) * math.sin(p.toe_in)
    ez = -math.sin(p.iT)
    tmax_lbf = p.Tmax_SL / LBF
    forces = []
    for i, (side, sy) in enumerate(((-1.0, 1.0), (1.0, -1.0)), start=1):
        thrust = _prod(_v(tmax_lbf), _p("atmosphere/sigma"), _p(f"fcs/dT{i}"), _p(f"fcs/k{i}"))
        forces.append(
            f'<force name="thrust{i}" frame="BODY">{_fn(thrust)}'
            f'<location unit="M"><x>{-p.xT!r}</x><y>{side * p.yT!r}</y><z>{-p.zT!r}</z></location>'
            f"<direction><x>{ex!r}</x><y>{sy * ey!r}</y><z>{ez!r}</z></direction></force>"
        )
        wm = _prod(_v(p.C_wm * p.A_inlet / FT**2), _p("aero/qbar-psf"), _p(f"fcs/w{i}"))
        forces.append(
            f'<force name="windmill{i}" frame="BODY">{_fn(wm)}'
            f'<location unit="M"><x>{-p.xT!r}</x><y>{side * p.yT!r}</y><z>0.0</z></location>'
            "<direction><x>-1.0</x><y>0.0</y><z>0.0</z></direction></force>"
        )
    return "".join(forces)


def jsbsim_model_xml(p: AircraftParams) -> str:
    """The JSBSim model of ``p`` (see the module docstring)."""
    aero, forces = _aero_axes(p), _engine_forces(p)
    props = "".join(f'<property value="{1.0 if n.startswith("fcs/k") else 0.0}">{n}</property>' for n in _INPUTS)
    return f"""<?xml version="1.0"?>
<!-- generated by fault_aircraft_env.jsbsim_check from {p.source or p.name}; do not edit -->
<fdm_config name="FaultTransport" version="2.0" release="BETA">
  <fileheader><author>fault-aircraft-env</author><description>{p.name}</description></fileheader>
  <metrics>
    <wingarea unit="M2">{p.S!r}</wingarea><wingspan unit="M">{p.b!r}</wingspan><chord unit="M">{p.cbar!r}</chord>
    <location name="AERORP" unit="M"><x>0</x><y>0</y><z>0</z></location>
    <location name="EYEPOINT" unit="M"><x>0</x><y>0</y><z>0</z></location>
    <location name="VRP" unit="M"><x>0</x><y>0</y><z>0</z></location>
  </metrics>
  <mass_balance>
    <ixx unit="KG*M2">{p.Ixx!r}</ixx><iyy unit="KG*M2">{p.Iyy!r}</iyy><izz unit="KG*M2">{p.Izz!r}</izz>
    <ixz unit="KG*M2">{p.Ixz!r}</ixz><ixy unit="KG*M2">0</ixy><iyz unit="KG*M2">0</iyz>
    <emptywt unit="KG">{p.m!r}</emptywt>
    <location name="CG" unit="M"><x>0</x><y>0</y><z>0</z></location>
  </mass_balance>
  <ground_reactions>
    <contact type="BOGEY" name="BELLY">
      <location unit="M"><x>0</x><y>0</y><z>-3</z></location>
      <static_friction>0.8</static_friction><dynamic_friction>0.5</dynamic_friction>
      <rolling_friction>0.02</rolling_friction><spring_coeff unit="LBS/FT">1e6</spring_coeff>
      <damping_coeff unit="LBS/FT/SEC">1e5</damping_coeff><max_steer unit="DEG">0</max_steer>
      <brake_group>NONE</brake_group><retractable>0</retractable>
    </contact>
  </ground_reactions>
  <propulsion/>
  <system name="inputs">{props}</system>
  <external_reactions>{forces}</external_reactions>
  <aerodynamics>{aero}</aerodynamics>
</fdm_config>
"""


def _planet_xml(g: float, h: float) -> str:
    r = PLANET_R
    gm = g * (r + h) ** 2
    return f"""<?xml version="1.0"?>
<planet name="flat-ish">
  <semimajor_axis unit="M">{r!r}</semimajor_axis>
  <semiminor_axis unit="M">{r!r}</semiminor_axis>
  <rotation_rate unit="RAD/SEC">0.0</rotation_rate>
  <GM unit="M3/SEC2">{gm!r}</GM>
  <J2>0.0</J2>
</planet>
"""


def _controls(tr, du, t):
    return tr.u + du(t)


def run_ours(params: AircraftParams, name: str, duration_s: float) -> dict[str, np.ndarray]:
    du, failure, _ = MANEUVERS[name]
    tr = trim_normal(params)
    res = simulate(
        params,
        tr.x,
        tr.u,
        duration_s,
        control=lambda t, x, y: _controls(tr, du, t),
        failures=failure,
        dt=0.01,
        ideal_actuators=True,
        stop_on_ground=False,
    )
    x, y = res.x, res.y
    return {
        "t": res.t,
        "alpha": y[:, 0],
        "beta": y[:, 1],
        "p": x[:, 3],
        "q": x[:, 4],
        "r": x[:, 5],
        "phi": x[:, 6],
        "theta": x[:, 7],
        "psi": x[:, 8],
        "V": y[:, 2],
        "h": x[:, 11],
    }


def run_jsbsim(params: AircraftParams, name: str, duration_s: float, workdir: Path | None = None) -> dict:
    import jsbsim

    du, failure, _ = MANEUVERS[name]
    tr = trim_normal(params)
    fault = compile_failures(parse_failures(failure), params)
    tmp = tempfile.TemporaryDirectory() if workdir is None else None
    root = Path(tmp.name) if tmp is not None else Path(workdir or ".")
    (root / "aircraft" / "FaultTransport").mkdir(parents=True, exist_ok=True)
    (root / "aircraft" / "FaultTransport" / "FaultTransport.xml").write_text(jsbsim_model_xml(params))
    h = float(tr.x[11])
    (root / "planet.xml").write_text(_planet_xml(9.80665, h * R_EARTH_GEOPOT / (R_EARTH_GEOPOT - h)))
    fdm = jsbsim.FGFDMExec(str(root), None)
    fdm.set_debug_level(0)
    fdm.load_planet(str(root / "planet.xml"), False)
    if not fdm.load_model("FaultTransport"):
        raise RuntimeError("JSBSim could not load the generated model")
    fdm.set_dt(DT_JSBSIM)
    h_geom = h * R_EARTH_GEOPOT / (R_EARTH_GEOPOT - h)
    x = tr.x
    for prop, val in (
        ("ic/h-sl-ft", h_geom / FT),
        ("ic/lat-gc-deg", 0.0),
        ("ic/long-gc-deg", 0.0),
        ("ic/u-fps", x[0] / FT),
        ("ic/v-fps", x[1] / FT),
        ("ic/w-fps", x[2] / FT),
        ("ic/p-rad_sec", 0.0),
        ("ic/q-rad_sec", 0.0),
        ("ic/r-rad_sec", 0.0),
        ("ic/phi-rad", x[6]),
        ("ic/theta-rad", x[7]),
        ("ic/psi-true-rad", x[8]),
    ):
        fdm.set_property_value(prop, val)
    fdm.run_ic()
    rows = []
    t = 0.0
    n = round(duration_s / DT_JSBSIM)
    for i in range(n + 1):
        u = _controls(tr, du, t)
        k1, k2, w1, w2 = engine_state(fault, t)
        for prop, val in zip(_INPUTS, (u[0], u[1], u[2], u[3], u[4], u[5], k1, k2, w1, w2), strict=True):
            fdm.set_property_value(prop, float(val))
        if i % 2 == 0:
            g = fdm.get_property_value
            rows.append(
                (
                    t,
                    g("aero/alpha-rad"),
                    g("aero/beta-rad"),
                    g("velocities/p-rad_sec"),
                    g("velocities/q-rad_sec"),
                    g("velocities/r-rad_sec"),
                    g("attitude/phi-rad"),
                    g("attitude/theta-rad"),
                    g("attitude/psi-rad"),
                    g("velocities/vt-fps") * FT,
                    g("position/h-sl-ft") * FT,
                )
            )
        if i == n:
            break
        fdm.run()
        t = fdm.get_sim_time()
    if tmp:
        tmp.cleanup()
    arr = np.array(rows)
    out = dict(zip(("t", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "V", "h"), arr.T, strict=True))
    # JSBSim altitude is geometric; convert back to geopotential as ours
    out["h"] = out["h"] * R_EARTH_GEOPOT / (R_EARTH_GEOPOT + out["h"])
    out["psi"] = np.unwrap(out["psi"])
    return out


_KEYS = {
    "alpha_deg": ("alpha", True),
    "beta_deg": ("beta", True),
    "p_deg_s": ("p", True),
    "q_deg_s": ("q", True),
    "r_deg_s": ("r", True),
    "phi_deg": ("phi", True),
    "theta_deg": ("theta", True),
    "psi_deg": ("psi", True),
    "V_m_s": ("V", False),
    "h_m": ("h", False),
}


def compare(ours: dict, theirs: dict) -> dict[str, float]:
    """Largest absolute difference of each signal, ours interpolated on JSBSim's times."""
    out = {}
    for key, (name, angle) in _KEYS.items():
        a = np.interp(theirs["t"], ours["t"], ours[name])
        d = np.max(np.abs(a - theirs[name]))
        out[key] = float(math.degrees(d) if angle else d)
    return out


def _plot(path: Path, name: str, ours: dict, theirs: dict) -> None:
    from matplotlib.figure import Figure  # no pyplot: no backend chosen, no global figure state

    fig = Figure(figsize=(11, 11))
    axes = fig.subplots(5, 2, sharex=True)
    for ax, (key, (sig, angle)) in zip(axes.flat, _KEYS.items(), strict=True):
        f = np.degrees if angle else (lambda v: v)
        ax.plot(ours["t"], f(ours[sig]), "b-", lw=1.2, label="fault-aircraft-env (RK4)")
        ax.plot(theirs["t"], f(theirs[sig]), "r--", lw=1.0, label="JSBSim")
        ax.set_ylabel(key, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    fig.suptitle(f"{name}: same aircraft, same inputs, from the same trim")
    fig.tight_layout()
    atomic_save(path, lambda fh: fig.savefig(fh, format="png", dpi=90))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fault_aircraft_env.jsbsim_check", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="folder for the overlay plots and the JSBSim model")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--duration", type=float, default=None, help="seconds per manoeuvre (default: 40, rudder step 30)")
    args = ap.parse_args(argv)
    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration <= 600):
        ap.error(f"--duration {args.duration}: allowed is a number of seconds in (0, 600]")
    params = default_params()
    result: dict = {
        "maneuvers": {},
        "settings": {"jsbsim_dt_s": DT_JSBSIM, "ours_dt_s": 0.01, "planet_radius_m": PLANET_R, "rotation_rate": 0.0},
    }
    if args.out:
        model = args.out / "FaultTransport.xml"
        args.out.mkdir(parents=True, exist_ok=True)
        model.write_text(jsbsim_model_xml(params))
    for name, (_, _, default_s) in MANEUVERS.items():
        duration = default_s if args.duration is None else args.duration
        ours = run_ours(params, name, duration)
        theirs = run_jsbsim(params, name, duration)
        diff = compare(ours, theirs)
        result["maneuvers"][name] = {"duration_s": duration, "max_abs_diff": diff}
        print(f"{name:18s} " + " ".join(f"{k}={v:.3g}" for k, v in diff.items()))
        if args.out:
            _plot(args.out / f"jsbsim_{name}.png", name, ours, theirs)
    if args.json:
        atomic_write_json(args.json, result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
