"""Reproduce the thesis' numbers and chapter-4 figures: ``python -m fault_aircraft_env.thesis``.

Recomputes every thesis number of docs/aircraft.md "How the model was checked": the normal,
engine-out (both set-ups) and rudder-jam trims, the crash times without control, and
the open-loop application of the post-failure trims (thesis Figures 4.1-4.8).
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .atomic import atomic_save, atomic_write_json
from .linearize import linearize, modes
from .params import AircraftParams, ParamsError, default_params, load_params
from .simulate import SimResult, simulate
from .trim import TrimResult, trim_elevator_jam, trim_engine_out, trim_normal, trim_rudder_jam

__all__ = ["ENGINE_OUT", "FAILURE_TIME_S", "RUDDER_JAM", "main", "reproduce"]

FAILURE_TIME_S = 100.0
ENGINE_OUT = {"type": "engine_out", "engine": 1, "onset_s": FAILURE_TIME_S, "ramp_s": 5.0}
RUDDER_JAM = {"type": "rudder_jam", "angle_deg": 2.0, "onset_s": FAILURE_TIME_S}
_TRIM_KEYS = ("dT1", "dT2", "de_deg", "da_deg", "dr_deg", "ih_deg", "alpha_deg", "beta_deg", "phi_deg")


def _row(tr: TrimResult) -> dict[str, float]:
    s = tr.summary_deg()
    return {k: s[k] for k in _TRIM_KEYS} | {"residual": tr.residual, "iterations": tr.iterations}


def open_loop_ramp(pre: np.ndarray, post: np.ndarray, t0: float, ramp_s: float = 5.0):
    """Controls ramped linearly from the pre- to the post-failure trim over ``ramp_s`` from ``t0``."""

    def control(t: float, _x, _y) -> np.ndarray:
        s = min(max((t - t0) / ramp_s, 0.0), 1.0)
        return pre + s * (post - pre)

    return control


def run_scenarios(params: AircraftParams, t_end: float = 300.0, dt: float = 0.02) -> dict[str, dict]:
    """Trims and the four chapter-4 simulations (no control / open-loop trim, per failure)."""
    normal = trim_normal(params)
    eo = trim_engine_out(params, setup="beta0")
    eo_phi0 = trim_engine_out(params, setup="phi0")
    rj = trim_rudder_jam(params)
    sims: dict[str, SimResult] = {}
    for name, failure, post in (("engine_out", ENGINE_OUT, eo), ("rudder_jam", RUDDER_JAM, rj)):
        sims[f"{name}/none"] = simulate(params, normal.x, normal.u, t_end, failures=failure, dt=dt)
        sims[f"{name}/trim"] = simulate(
            params,
            normal.x,
            normal.u,
            t_end,
            failures=failure,
            dt=dt,
            control=open_loop_ramp(normal.u, post.u, FAILURE_TIME_S),
        )
    return {"trims": {"normal": normal, "engine_out": eo, "engine_out_phi0": eo_phi0, "rudder_jam": rj}, "sims": sims}


def reproduce(params: AircraftParams | None = None, t_end: float = 300.0, dt: float = 0.02) -> tuple[dict, dict]:
    """The reproduction numbers (JSON-ready dict) and the raw scenario results."""
    params = params or default_params()
    res = run_scenarios(params, t_end=t_end, dt=dt)
    trims, sims = res["trims"], res["sims"]
    out: dict = {name: _row(tr) for name, tr in trims.items()}
    out["elevator_jam_8deg"] = _row(trim_elevator_jam(params, de=math.radians(8.0)))
    out["elevator_jam_0deg"] = _row(trim_elevator_jam(params, de=0.0))
    out["crash_after_failure_s"] = {
        k: (None if sims[f"{k}/none"].crash_time_s is None else sims[f"{k}/none"].crash_time_s - FAILURE_TIME_S)
        for k in ("engine_out", "rudder_jam")
    }
    out["open_loop_trim_survives"] = {k: sims[f"{k}/trim"].status == "time_limit" for k in ("engine_out", "rudder_jam")}
    out["open_loop_final"] = {
        k: {
            "altitude_m": float(sims[f"{k}/trim"].x[-1, 11]),
            "y_E_m": float(sims[f"{k}/trim"].x[-1, 10]),
            "beta_deg": math.degrees(sims[f"{k}/trim"].y[-1, 1]),
        }
        for k in ("engine_out", "rudder_jam")
    }
    out["modes_normal"] = modes(linearize(params, trims["normal"]))
    out["settings"] = {
        "dt_s": dt,
        "t_end_s": t_end,
        "failure_time_s": FAILURE_TIME_S,
        "ideal_actuators": True,
        "aircraft": params.name,
    }
    return out, res


def plot_chapter4(res: dict, out_dir: Path) -> list[Path]:
    """Thesis Figures 4.1-4.8: altitude, y displacement, sideslip and alpha against time."""
    from matplotlib.figure import Figure  # no pyplot: no backend chosen, no global figure state

    paths = []
    for name, title in (
        ("engine_out", "Left engine full thrust loss at t = 100 s (Fig. 4.1-4.4)"),
        ("rudder_jam", "Rudder jam at 2 deg at t = 100 s (Fig. 4.5-4.8)"),
    ):
        fig = Figure(figsize=(11, 7))
        axes = fig.subplots(2, 2, sharex=True)
        for policy, style, label in (("none", "r-", "without control"), ("trim", "b-", "post-failure trim, open loop")):
            s = res["sims"][f"{name}/{policy}"]
            axes[0, 0].plot(s.t, s.x[:, 11], style, label=label)
            axes[0, 1].plot(s.t, s.x[:, 10], style, label=label)
            axes[1, 0].plot(s.t, np.degrees(s.y[:, 1]), style, label=label)
            axes[1, 1].plot(s.t, np.degrees(s.y[:, 0]), style, label=label)
        for ax, lab in zip(
            axes.flat,
            ("altitude h [m]", "y displacement y_E [m]", "sideslip beta [deg]", "angle of attack alpha [deg]"),
            strict=True,
        ):
            ax.set_ylabel(lab)
            ax.axvline(FAILURE_TIME_S, color="k", lw=0.8, ls=":")
            ax.grid(True, alpha=0.3)
        axes[1, 0].set_xlabel("t [s]")
        axes[1, 1].set_xlabel("t [s]")
        axes[1, 1].set_ylim(-5, 20)
        axes[0, 0].legend(loc="lower left")
        fig.suptitle(title)
        fig.tight_layout()
        path = out_dir / f"thesis_ch4_{name}.png"
        atomic_save(path, functools.partial(fig.savefig, format="png", dpi=110))
        paths.append(path)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fault_aircraft_env.thesis", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="folder for the PNG figures")
    ap.add_argument("--json", type=Path, default=None, help="file for the numbers (JSON)")
    ap.add_argument("--aircraft", type=Path, default=None, help="aircraft data file (default: the thesis transport)")
    ap.add_argument("--dt", type=float, default=0.02, help="RK4 step, s (default 0.02, as the reference run)")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.dt) and 0 < args.dt <= 0.1):
        ap.error(f"--dt {args.dt} must be in (0, 0.1] s")
    try:
        params = load_params(args.aircraft) if args.aircraft else default_params()
    except ParamsError as exc:
        ap.error(f"--aircraft: {exc}")
    t0 = time.perf_counter()
    numbers, res = reproduce(params, dt=args.dt)
    numbers["wall_time_s"] = time.perf_counter() - t0
    if args.json:
        atomic_write_json(args.json, numbers)
    if args.out:
        for p in plot_chapter4(res, args.out):
            print(f"wrote {p}")
    _print_table(numbers)
    return 0


def _print_table(n: dict) -> None:
    rows = [
        ("normal dT1 = dT2", "0.236145", f"{n['normal']['dT1']:.6f}"),
        ("normal ih [deg]", "-1.1", f"{n['normal']['ih_deg']:.5f}"),
        (
            "engine-out dT2",
            "0.600453",
            f"{n['engine_out']['dT2']:.6f} (phi=0 set-up {n['engine_out_phi0']['dT2']:.6f})",
        ),
        ("engine-out de [deg]", "4.021679", f"{n['engine_out']['de_deg']:.5f}"),
        ("engine-out da [deg]", "1.479276", f"{n['engine_out']['da_deg']:.5f}"),
        ("engine-out dr [deg]", "-2.296550", f"{n['engine_out']['dr_deg']:.5f}"),
        ("engine-out phi [deg]", "-", f"{n['engine_out']['phi_deg']:.4f}"),
        ("rudder-jam dT1", "0.458154", f"{n['rudder_jam']['dT1']:.6f}"),
        ("rudder-jam dT2", "0.014137", f"{n['rudder_jam']['dT2']:.6f}"),
        ("rudder-jam de [deg]", "4.002206", f"{n['rudder_jam']['de_deg']:.6f}"),
        ("rudder-jam da [deg]", "1.114162", f"{n['rudder_jam']['da_deg']:.6f}"),
        ("rudder-jam beta [deg]", "-", f"{n['rudder_jam']['beta_deg']:.4f}"),
        ("engine-out crash after failure [s]", "~44", _fmt(n["crash_after_failure_s"]["engine_out"])),
        ("rudder-jam crash after failure [s]", "~30", _fmt(n["crash_after_failure_s"]["rudder_jam"])),
        (
            "open-loop trim survives (EO, RJ)",
            "yes, yes",
            ", ".join("yes" if v else "no" for v in n["open_loop_trim_survives"].values()),
        ),
    ]
    w = max(len(r[0]) for r in rows)
    print(f"{'quantity':<{w}}  {'thesis':>10}  this model")
    for q, t, m in rows:
        print(f"{q:<{w}}  {t:>10}  {m}")
    sys.stdout.flush()


def _fmt(v: float | None) -> str:
    return "no crash" if v is None else f"{v:.2f}"


if __name__ == "__main__":
    raise SystemExit(main())
