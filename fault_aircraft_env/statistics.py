"""The statistics of a benchmark's results, in one place.

Of one policy's episodes on a suite (:func:`score_policy`, :func:`aggregate`): the survival
rate with its Wilson 95 % interval, and the mean of every metric with its 95 % t-interval,
overall, per failure type and per recoverability.

Over seeds and scenarios, with the conventions of Agarwal et al., "Deep reinforcement
learning at the edge of the statistical precipice" (NeurIPS 2021), through their library,
rliable (the ``rl`` extra). A configuration (an algorithm with its settings) is trained
with several seeds; each run
flies every scenario of a suite. Its scores form a (runs x scenarios) matrix, scenarios
playing the role of rliable's tasks. For each configuration:

- the interquartile mean (IQM) and the mean of the scores, each with a stratified-bootstrap
  95 % interval: runs resampled within each scenario, and the scenarios resampled too
  (rliable's ``task_bootstrap``), since a suite is itself a sample of scenarios;
- against a named baseline (LQR by default): the probability of improvement, P(X > Y),
  the chance that a run of the configuration outscores the baseline on a random scenario,
  with its bootstrap interval;
- performance profiles: the fraction of (run, scenario) scores above each threshold.

The classical baselines are deterministic, so they are one "run" each.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = [
    "aggregate",
    "configuration_statistics",
    "performance_profiles",
    "probability_of_improvement",
    "score_matrix",
    "score_policy",
]


#: the metrics of an episode row (``evaluation.episode_metrics`` computes them), in table order
METRICS = (
    "score",
    "return",
    "max_altitude_loss_m",
    "final_altitude_err_m",
    "final_airspeed_err_m_s",
    "final_heading_err_deg",
    "final_sideslip_deg",
    "ise_altitude",
    "ise_airspeed",
    "ise_heading",
    "ise_sideslip",
    "nmae",
    "control_effort",
    "surface_travel_deg",
    "throttle_travel",
    "action_rate",
    "time_to_recover_s",
    "peak_sideslip_deg",
    "peak_bank_deg",
    "peak_nz",
    "min_nz",
    "onset_elevator_offset_deg",
)


def _t_ci(values: np.ndarray) -> tuple[float, float, float]:
    from scipy.special import stdtrit  # the t quantile, without scipy.stats' slow import

    v = values[np.isfinite(values)]
    if v.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(v.mean())
    if v.size < 2:
        return mean, math.nan, math.nan
    half = float(stdtrit(v.size - 1, 0.975) * v.std(ddof=1) / math.sqrt(v.size))
    return mean, mean - half, mean + half


def _wilson(k: int, n: int) -> tuple[float, float]:
    if n == 0:
        return math.nan, math.nan
    z = 1.959963984540054
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, c - h), min(1.0, c + h)


def aggregate(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Survival rate (Wilson 95 % interval), and mean with 95 % t-interval of every metric."""
    n = len(rows)
    k = sum(bool(r["survived"]) for r in rows)
    lo, hi = _wilson(k, n)
    out: dict[str, Any] = {"episodes": n, "survival_rate": k / n if n else math.nan, "survival_ci95": [lo, hi]}
    terms: dict[str, int] = {}
    for r in rows:
        terms[r["termination"]] = terms.get(r["termination"], 0) + 1
    out["terminations"] = terms
    for m in METRICS:
        vals = np.array([r[m] for r in rows], dtype=float)
        mean, a, b = _t_ci(vals)
        out[m] = {"mean": mean, "ci95": [a, b], "n": int(np.isfinite(vals).sum())}
    return out


def score_policy(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """``summary``, ``by_failure`` and ``by_recoverability`` for one policy's episodes."""
    summary = aggregate(rows)
    summary["score_ci95"] = summary["score"]["ci95"]
    summary["score"] = summary["score"]["mean"]
    by_failure: dict[str, Any] = {}
    for label in sorted({r["failure_type"] for r in rows}):
        by_failure[label] = aggregate([r for r in rows if r["failure_type"] == label])
    groups = {}
    for name, flag in (("recoverable", True), ("unrecoverable", False)):
        sel = [r for r in rows if r["recoverable"] is flag]
        if sel:
            groups[name] = aggregate(sel)
    perturbed = [r for r in rows if r.get("model_uncertainty", 0.0) > 0.0]
    if perturbed:  # the aircraft flown was not the controllers' model
        groups["perturbed aircraft"] = aggregate(perturbed)
    return {"summary": summary, "by_failure": by_failure, "by_recoverability": groups}


def score_matrix(runs: Sequence[Sequence[Mapping[str, Any]]]) -> np.ndarray:
    """(runs x scenarios) scores from each run's episode rows (in the same scenario order)."""
    ids = [[r["scenario"] for r in rows] for rows in runs]
    if any(i != ids[0] for i in ids):
        raise ValueError("every run of a configuration must fly the same scenarios in the same order")
    return np.array([[float(r["score"]) for r in rows] for rows in runs])


@contextlib.contextmanager
def _quiet_arch():
    """rliable hands arch a RandomState, which arch now answers with a FutureWarning per call;
    the intervals are right, so users need not see it."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
        yield


@contextlib.contextmanager
def _seeded(seed: int):
    """NumPy's global generator seeded for the duration, then put back as it was. rliable
    (1.2.0) takes a ``random_state`` but its stratified bootstrap draws its indices from the
    global generator, so without this an interval changed from run to run (and with the
    configurations bootstrapped before it)."""
    state = np.random.get_state()  # noqa: NPY002 (the generator rliable draws from)
    np.random.seed(seed)  # noqa: NPY002 (the generator rliable draws from)
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002 (the generator rliable draws from)


def probability_of_improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """P(X > Y) on each scenario, ties counting half, averaged over the scenarios, for
    (runs x scenarios) matrices: the value of rliable's ``metrics.probability_of_improvement``,
    computed at once. rliable's calls SciPy's Mann-Whitney test once per scenario and per
    bootstrap replicate (200,000 calls per pair on a 100-scenario suite at 2000 replicates),
    and those calls took most of evaluate.py's time after the episodes were flown."""
    x, y = scores_x[:, None, :], scores_y[None, :, :]
    return float(np.mean((x > y) + 0.5 * (x == y)))


def configuration_statistics(
    scores: Mapping[str, np.ndarray], baseline: str | None = "lqr", reps: int = 2000, seed: int = 0
) -> dict[str, dict[str, Any]]:
    """IQM and mean with stratified-bootstrap 95 % intervals for each configuration, and the
    probability of improvement over ``baseline`` (if it is among them)."""
    from rliable import library as rly
    from rliable import metrics

    def aggregates(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x), metrics.aggregate_mean(x)])

    def estimate(value, func, **kwargs):  # one configuration (or pair), bootstrapped on its own
        with _quiet_arch(), _seeded(seed):
            point, interval = rly.get_interval_estimates(
                {"x": value}, func, reps=reps, random_state=np.random.RandomState(seed), **kwargs
            )
        return point["x"], interval["x"]

    # each configuration bootstrapped on its own from ``seed``, so that its interval depends on
    # its scores alone: the same runs get the same interval in every table and every run
    out: dict[str, dict[str, Any]] = {}
    for name, m in scores.items():
        point, interval = estimate(m, aggregates, task_bootstrap=True)
        out[name] = {
            "runs": int(m.shape[0]),
            "scenarios": int(m.shape[1]),
            "iqm": float(point[0]),
            "iqm_ci95": [float(interval[0, 0]), float(interval[1, 0])],
            "mean": float(point[1]),
            "mean_ci95": [float(interval[0, 1]), float(interval[1, 1])],
        }
    if baseline is not None and baseline in scores:
        for name in scores:
            if name == baseline:
                continue
            point, interval = estimate((scores[name], scores[baseline]), probability_of_improvement)
            out[name][f"p_improvement_over_{baseline}"] = float(np.squeeze(point))
            lo, hi = np.squeeze(interval)
            out[name][f"p_improvement_over_{baseline}_ci95"] = [float(lo), float(hi)]
    return out


def performance_profiles(scores: Mapping[str, np.ndarray], reps: int = 2000):
    """Performance profiles: for each configuration the fraction of its (run, scenario) scores
    above each threshold of ``taus`` (0-100), with stratified-bootstrap 95 % bands. Returns
    ``(taus, profiles, bands)``."""
    from rliable import library as rly

    taus = np.linspace(0.0, 100.0, 101)
    with _quiet_arch(), _seeded(0):
        profiles, cis = rly.create_performance_profile(dict(scores), taus, reps=reps)
    return taus, profiles, cis
