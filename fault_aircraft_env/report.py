"""Tables, CSV and plots of evaluation results (written atomically)."""

from __future__ import annotations

import csv
import functools
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_save
from .evaluation import METRICS, failure_parts

__all__ = ["csv_text", "format_table", "json_safe", "plot_histories", "plot_summary"]

_COLUMNS = (
    ("n", 4),
    ("survival", 9),
    ("score", 14),
    ("alt loss m", 11),
    ("recover s", 10),
    ("hdg err", 8),
    ("ISE alt", 10),
    ("nMAE", 7),
    ("|da|", 6),
)


def json_safe(obj: Any) -> Any:
    """NaN/inf -> None and numpy scalars -> Python, so the JSON is strict."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    return obj


def configuration_members(doc: dict[str, Any]) -> dict[str, list[str]]:
    """Each ``NAME=GLOB`` configuration of an ``evaluate.py --json`` document and the
    policies (runs) it pools; empty for a file that flew none."""
    return {name: list(c["members"]) for name, c in (doc.get("configurations") or {}).items()}


def _fmt(v: float, digits: int = 1) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def survival_text(rate: float) -> str:
    """A survival rate in whole percent, unless rounding would hide a crash (99.5 % is not
    "100 %") or a survivor (0.4 % is not "0 %")."""
    text = f"{100 * rate:.0f}"
    if (text == "100" and rate < 1.0) or (text == "0" and rate > 0.0):
        text = f"{100 * rate:.1f}"
    return text + " %"


_LABEL_WIDTH = 18  # the longest failure label ("vertical_tail_loss", "perturbed aircraft")


def _row(policy: str, label: str, agg: dict[str, Any], width: int = 14) -> str:
    s = agg["score"]
    sc = (
        f"{_fmt(s['mean'])} +-{_fmt((s['ci95'][1] - s['ci95'][0]) / 2)}"
        if s["ci95"][0] is not None and math.isfinite(s["ci95"][0])
        else _fmt(s["mean"])
    )
    cells = [
        str(agg["episodes"]),
        survival_text(agg["survival_rate"]),
        sc,
        _fmt(agg["max_altitude_loss_m"]["mean"]),
        _fmt(agg["time_to_recover_s"]["mean"]),
        _fmt(agg["final_heading_err_deg"]["mean"], 2),
        _fmt(agg["ise_altitude"]["mean"], 0),
        _fmt(agg["nmae"]["mean"], 3),
        _fmt(agg["action_rate"]["mean"], 3),
    ]
    return f"{policy:<{width}s} {label:<{_LABEL_WIDTH}s} " + " ".join(
        f"{c:>{w}s}" for c, (_, w) in zip(cells, _COLUMNS, strict=True)
    )


def format_table(scored: dict[str, dict[str, Any]]) -> str:
    """One row per policy and failure type, then recoverable, unrecoverable and all."""
    width = max([14, *(len(p) for p in scored)])
    head = f"{'policy':<{width}s} {'failure':<{_LABEL_WIDTH}s} " + " ".join(f"{n:>{w}s}" for n, w in _COLUMNS)
    lines = [head, "-" * len(head)]
    for policy, res in scored.items():
        for label, agg in res["by_failure"].items():
            lines.append(_row(policy, label, agg, width))
        for label, agg in res.get("by_recoverability", {}).items():
            lines.append(_row(policy, label, agg, width))
        summary = res["summary"] | {"score": {"mean": res["summary"]["score"], "ci95": res["summary"]["score_ci95"]}}
        lines.append(_row(policy, "ALL", summary, width))
        lines.append("")
    return "\n".join(lines)


def csv_text(episodes: dict[str, list[dict]]) -> str:
    """The per-episode table (one row per policy and scenario) as CSV text."""
    cols = ["policy", "scenario", "seed", "failure_type", "recoverable", "survived", "termination", "steps", *METRICS]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(cols)
    for policy, rows in episodes.items():
        for r in rows:
            w.writerow(
                [
                    policy,
                    *(("" if isinstance(r.get(c), float) and not math.isfinite(r[c]) else r.get(c)) for c in cols[1:]),
                ]
            )
    return buf.getvalue()


def plot_histories(out_dir: Path, episodes: dict[str, list[dict]], max_scenarios: int) -> list[Path]:
    """Time histories per scenario with the policies overlaid (as the thesis' figures)."""
    from matplotlib.figure import Figure  # no pyplot: no backend chosen, no global figure state

    paths = []
    policies = list(episodes)
    n = min(max_scenarios, min(len(v) for v in episodes.values()))
    panels = (
        ("altitude [m]", lambda h: h["x"][:, 11]),
        ("airspeed [m/s]", lambda h: np.linalg.norm(h["x"][:, :3], axis=1)),
        ("heading [deg]", lambda h: np.degrees(h["x"][:, 8])),
        ("bank [deg]", lambda h: np.degrees(h["x"][:, 6])),
        ("sideslip [deg]", lambda h: np.degrees(np.arcsin(h["x"][:, 1] / np.linalg.norm(h["x"][:, :3], axis=1)))),
        ("alpha [deg]", lambda h: np.degrees(h["alpha"])),
    )
    for j in range(n):
        rows = [episodes[p][j] for p in policies]
        if any("_history" not in r for r in rows):
            continue
        fig = Figure(figsize=(11, 8))
        axes = fig.subplots(3, 2, sharex=True)
        for p, r in zip(policies, rows, strict=True):
            h = r["_history"]
            for ax, (label, fn) in zip(axes.flat, panels, strict=True):
                ax.plot(h["t"], fn(h), lw=1.1, label=f"{p} ({r['termination']})")
                ax.set_ylabel(label, fontsize=8)
        onset = [f["onset_s"] for f in failure_parts(rows[0]["failure"]) if "onset_s" in f]
        for ax in axes.flat:
            ax.grid(True, alpha=0.3)
            if onset:
                ax.axvline(min(onset), color="k", ls=":", lw=0.8)
        axes[0, 0].legend(fontsize=7)
        axes[-1, 0].set_xlabel("t [s]")
        axes[-1, 1].set_xlabel("t [s]")
        fig.suptitle(f"{rows[0]['scenario']}: {rows[0]['failure']}", fontsize=9)
        fig.tight_layout()
        path = out_dir / f"history_{rows[0]['scenario']}.png"
        atomic_save(path, functools.partial(fig.savefig, format="png", dpi=90))
        paths.append(path)
    return paths


def plot_summary(path: Path, scored: dict[str, dict[str, Any]]) -> None:
    """Bar chart of survival rate and score by failure type, one bar per policy."""
    from matplotlib.figure import Figure  # no pyplot: no backend chosen, no global figure state

    policies = list(scored)
    labels = sorted({lab for res in scored.values() for lab in res["by_failure"]})
    x = np.arange(len(labels))
    w = 0.8 / max(1, len(policies))
    fig = Figure(figsize=(12, 4.5))
    axes = fig.subplots(1, 2)
    for k, p in enumerate(policies):
        bf = scored[p]["by_failure"]
        surv = [100 * bf[lab]["survival_rate"] if lab in bf else 0 for lab in labels]
        score = [bf[lab]["score"]["mean"] if lab in bf else 0 for lab in labels]
        axes[0].bar(x + k * w, surv, w, label=p)
        axes[1].bar(x + k * w, score, w, label=p)
    for ax, title in zip(axes, ("survival rate [%]", "score (0-100)"), strict=True):
        ax.set_xticks(x + 0.4 - w / 2, labels, rotation=20, fontsize=8)
        ax.set_title(title)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    atomic_save(path, lambda fh: fig.savefig(fh, format="png", dpi=100))


def plot_performance_profiles(path: Path, scores: dict[str, np.ndarray], reps: int = 2000) -> None:
    """Performance profiles of (runs x scenarios) score matrices
    (:func:`~fault_aircraft_env.statistics.performance_profiles`), with their bootstrap bands."""
    from matplotlib.figure import Figure
    from rliable import plot_utils

    from .statistics import performance_profiles

    taus, profiles, cis = performance_profiles(scores, reps=reps)
    fig = Figure(figsize=(7, 4.5))
    ax = fig.subplots()
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, xlabel="score threshold", ax=ax)
    ax.legend(list(scores), loc="lower left")
    fig.tight_layout()
    atomic_save(path, lambda fh: fig.savefig(fh, format="png", dpi=120))
