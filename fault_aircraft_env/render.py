"""Live time-history dashboard for ``render_mode`` "rgb_array" and "human".

Draws on a matplotlib ``Figure`` with the Agg canvas, so it works headless; "human"
also shows it in a window when an interactive backend is available.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["Dashboard"]

_PANELS = (
    ("altitude [m]", ("h",)),
    ("airspeed [m/s]", ("V",)),
    ("attitude [deg]", ("phi", "theta", "psi_err")),
    ("sideslip, alpha [deg]", ("beta", "alpha")),
    ("surfaces [deg]", ("de", "da", "dr", "ih")),
    ("throttles [-]", ("dT1", "dT2")),
)


class Dashboard:
    """Accumulates one episode's history and draws it as six panels."""

    def __init__(self) -> None:
        self.rows: list[dict[str, float]] = []
        self.onset_s: float | None = None
        self._fig = None
        self._window: Any = None

    def reset(self, onset_s: float | None) -> None:
        self.rows = []
        self.onset_s = onset_s

    def record(
        self, t: float, x: np.ndarray, u: np.ndarray, V: float, alpha: float, beta: float, psi_ref: float
    ) -> None:
        d = math.degrees
        self.rows.append(
            {
                "t": t,
                "h": x[11],
                "V": V,
                "phi": d(x[6]),
                "theta": d(x[7]),
                "psi_err": d((x[8] - psi_ref + math.pi) % (2 * math.pi) - math.pi),
                "beta": d(beta),
                "alpha": d(alpha),
                "de": d(u[2]),
                "da": d(u[3]),
                "dr": d(u[4]),
                "ih": d(u[5]),
                "dT1": u[0],
                "dT2": u[1],
            }
        )

    def _draw(self):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        if self._fig is None:
            self._fig = Figure(figsize=(9, 6), dpi=80)
            FigureCanvasAgg(self._fig)
        fig = self._fig
        fig.clear()
        axes = fig.subplots(3, 2, sharex=True)
        t = [r["t"] for r in self.rows]
        for ax, (title, keys) in zip(axes.flat, _PANELS, strict=True):
            for k in keys:
                ax.plot(t, [r[k] for r in self.rows], label=k, lw=1.2)
            if self.onset_s is not None:
                ax.axvline(self.onset_s, color="r", ls="--", lw=0.8)
            ax.set_ylabel(title, fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(True, alpha=0.3)
            if len(keys) > 1:
                ax.legend(fontsize=6, loc="upper left")
        for ax in axes[-1]:
            ax.set_xlabel("t [s]", fontsize=8)
        fig.tight_layout()
        fig.canvas.draw()
        return fig

    def rgb_array(self) -> np.ndarray:
        fig = self._draw()
        return np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()

    def show(self) -> None:
        import matplotlib
        import matplotlib.pyplot as plt

        img = self.rgb_array()
        if matplotlib.get_backend().lower() in ("agg", "pdf", "svg", "ps", "cairo", "template"):
            return  # headless: the image is drawn, there is no window to show it in
        if self._window is None:
            plt.ion()
            _, ax = plt.subplots(figsize=(9, 6))
            ax.axis("off")
            self._window = ax.imshow(img)
        else:
            self._window.set_data(img)
        plt.pause(0.001)

    def close(self) -> None:
        self._fig = None
        self._window = None

    def __getstate__(self):
        return {"rows": self.rows, "onset_s": self.onset_s, "_fig": None, "_window": None}
