"""Statistics over seeds and scenarios, with the conventions of Agarwal et al., "Deep
reinforcement learning at the edge of the statistical precipice" (NeurIPS 2021), through
their library, rliable.

A configuration (an algorithm with its settings) is trained with several seeds; each run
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
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["configuration_statistics", "plot_performance_profiles", "probability_of_improvement", "score_matrix"]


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


def plot_performance_profiles(path, scores: Mapping[str, np.ndarray], reps: int = 2000) -> None:
    """Performance profiles (fraction of scores above each threshold, with bootstrap bands)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library as rly
    from rliable import plot_utils

    from fault_aircraft_env.atomic import atomic_save

    taus = np.linspace(0.0, 100.0, 101)
    with _quiet_arch(), _seeded(0):
        profiles, cis = rly.create_performance_profile(dict(scores), taus, reps=reps)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, xlabel="score threshold", ax=ax)
    ax.legend(list(scores), loc="lower left")
    fig.tight_layout()
    atomic_save(path, lambda fh: fig.savefig(fh, format="png", dpi=120))
    plt.close(fig)
