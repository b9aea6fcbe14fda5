"""Figures like the thesis' 5.6-5.31 and 6.1-6.6: ``python scripts/baseline_figures.py --out DIR``.

For each thesis failure (engine out, rudder jam 2 deg, elevator jam 8 and 0 deg, at
t = 10 s, 4000 m, Mach 0.5) the policies none, trim (open loop) and lqr are overlaid;
for the rudder jam also the linear (lqr) against the nonlinear (sdre) regulator.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from fault_aircraft_env.atomic import atomic_save
from fault_aircraft_env.baselines import make_policy
from fault_aircraft_env.baselines.rollout import fly
from fault_aircraft_env.env import FaultAircraftEnv

INIT = {"altitude_m": 4000.0, "mach": 0.5, "heading_deg": 0.0}
CASES = {
    "engine_out": {"type": "engine_out", "engine": 1, "onset_s": 10.0, "ramp_s": 5.0},
    "rudder_jam_2deg": {"type": "rudder_jam", "angle_deg": 2.0, "onset_s": 10.0},
    "elevator_jam_8deg": {"type": "elevator_jam", "angle_deg": 8.0, "onset_s": 10.0},
    "elevator_jam_0deg": {"type": "elevator_jam", "angle_deg": 0.0, "onset_s": 10.0},
}
PANELS = [
    ("alpha [deg]", lambda h: np.degrees(h["alpha"])),
    ("beta [deg]", lambda h: np.degrees(h["beta"])),
    ("theta [deg]", lambda h: np.degrees(h["x"][:, 7])),
    ("phi [deg]", lambda h: np.degrees(h["x"][:, 6])),
    ("psi [deg]", lambda h: np.degrees(h["x"][:, 8])),
    ("altitude [m]", lambda h: h["x"][:, 11]),
    ("y_E [m]", lambda h: h["x"][:, 10]),
    ("p, q, r [deg/s]", None),
    ("u, v, w [m/s]", None),
    ("de, da, dr, ih [deg]", None),
    ("throttles", None),
    ("airspeed [m/s]", lambda h: h["airspeed"]),
]


def _plot(histories: dict, title: str, path: Path) -> None:
    fig, axes = plt.subplots(4, 3, figsize=(14, 12), sharex=True)
    styles = {"none": "r-", "trim": "g-", "lqr": "b-", "sdre": "m--"}
    for ax, (label, fn) in zip(axes.flat, PANELS, strict=True):
        for name, h in histories.items():
            st = styles[name]
            if fn is not None:
                ax.plot(h["t"], fn(h), st, lw=1, label=name)
            elif label.startswith("p, q"):
                for j, ls in zip((3, 4, 5), ("-", "--", ":"), strict=True):
                    ax.plot(h["t"], np.degrees(h["x"][:, j]), st[0] + ls, lw=0.8)
            elif label.startswith("u, v"):
                for j, ls in zip((0, 1, 2), ("-", "--", ":"), strict=True):
                    ax.plot(h["t"], h["x"][:, j], st[0] + ls, lw=0.8)
            elif label.startswith("de"):
                for j, ls in zip((2, 3, 4, 5), ("-", "--", ":", "-."), strict=True):
                    ax.plot(h["t"], np.degrees(h["u"][:, j]), st[0] + ls, lw=0.8)
            else:
                for j, ls in zip((0, 1), ("-", "--"), strict=True):
                    ax.plot(h["t"], h["u"][:, j], st[0] + ls, lw=0.8)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.axvline(10.0, color="k", lw=0.6, ls=":")
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title + "  (line styles in multi-signal panels: first -, second --, third :, fourth -.)")
    fig.tight_layout()
    atomic_save(path, lambda fh: fig.savefig(fh, format="png", dpi=90))
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/figures"))
    ap.add_argument("--episode-s", type=float, default=100.0)
    args = ap.parse_args(argv)
    for case, failure in CASES.items():
        hist = {}
        for name in ("none", "trim", "lqr", "sdre"):
            env = FaultAircraftEnv(episode_s=args.episode_s)
            hist[name] = fly(env, make_policy(name, env), {"failure": failure, "initial": INIT})
        _plot(
            {k: hist[k] for k in ("none", "trim", "lqr")},
            f"{case}: none, open-loop trim, LQR",
            args.out / f"policies_{case}.png",
        )
        if case.startswith("rudder"):
            _plot(
                {k: hist[k] for k in ("trim", "lqr", "sdre")},
                f"{case}: linear (LQR) and nonlinear (SDRE) regulators, open loop",
                args.out / f"lqr_vs_sdre_{case}.png",
            )
        for name, h in hist.items():
            end = h["info"].get("termination", "survived")
            dh = np.max(np.abs(h["x"][h["t"] > 10, 11] - 4000.0))
            print(
                f"{case:18s} {name:5s} {end:14s} t_end {h['t'][-1]:6.1f} s  max |dh| {dh:8.1f} m  "
                f"final beta {math.degrees(h['beta'][-1]):6.2f} deg"
            )
    print(f"figures in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
