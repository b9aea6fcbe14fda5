"""Statistics over seeds and scenarios (rliable): closed-form cases."""

import json

import numpy as np
import pytest

from fault_aircraft_env.agents import evaluate_cli as evaluate
from fault_aircraft_env.statistics import configuration_statistics, score_matrix


def test_iqm_mean_and_probability_of_improvement_in_closed_form():
    rng = np.random.default_rng(0)
    base = rng.uniform(40, 60, (1, 50))  # a deterministic baseline: one run, 50 scenarios
    better = base + 10 + rng.uniform(0, 1, (5, 50))  # five seeds, every one above it everywhere
    stats = configuration_statistics({"agent": better, "lqr": base}, baseline="lqr", reps=100)
    a, b = stats["agent"], stats["lqr"]
    assert a["runs"] == 5 and a["scenarios"] == 50
    assert a["mean"] == pytest.approx(better.mean(), rel=1e-9)
    flat = np.sort(better.ravel())  # 250 scores: the IQM drops 62 at each end (25 %, rounded down)
    assert a["iqm"] == pytest.approx(flat[62:188].mean(), rel=1e-9)
    assert a["iqm_ci95"][0] <= a["iqm"] <= a["iqm_ci95"][1] and a["mean_ci95"][0] < a["mean_ci95"][1]
    assert a["p_improvement_over_lqr"] == 1.0 and "p_improvement_over_lqr" not in b
    same = configuration_statistics({"x": base, "lqr": base}, reps=100)
    assert same["x"]["p_improvement_over_lqr"] == pytest.approx(0.5)  # ties count half


def test_a_configurations_intervals_do_not_depend_on_the_others_beside_it():
    # an interval is a function of that configuration's scores and the seed alone, so the same
    # runs get the same interval in every table and every run (exactly: the same bootstrap
    # draws), and the caller's global NumPy generator is left where it was
    rng = np.random.default_rng(1)
    base, a, b = rng.uniform(30, 70, (1, 40)), rng.uniform(30, 70, (5, 40)), rng.uniform(30, 70, (3, 40))
    np.random.seed(7)  # noqa: NPY002
    expected = np.random.rand()  # noqa: NPY002
    np.random.seed(7)  # noqa: NPY002
    alone = configuration_statistics({"a": a, "lqr": base}, reps=200)
    assert np.random.rand() == expected  # noqa: NPY002
    beside = configuration_statistics({"b": b, "lqr": base, "a": a}, reps=200)
    for name in ("a", "lqr"):
        for key in ("iqm_ci95", "mean_ci95"):
            assert beside[name][key] == alone[name][key], (name, key)
    assert beside["a"]["p_improvement_over_lqr_ci95"] == alone["a"]["p_improvement_over_lqr_ci95"]


def test_probability_of_improvement_equals_rliables():
    from rliable import metrics

    from fault_aircraft_env.statistics import probability_of_improvement

    rng = np.random.default_rng(2)
    x = rng.integers(0, 6, (5, 30)).astype(float)  # few values: many ties
    y = rng.integers(0, 6, (3, 30)).astype(float)
    y[:, 0] = x[:3, 0]  # a scenario where y's runs repeat x's first three
    assert probability_of_improvement(x, y) == pytest.approx(metrics.probability_of_improvement(x, y), abs=1e-12)
    assert probability_of_improvement(x, x) == pytest.approx(0.5, abs=1e-12)


def test_runs_must_fly_the_same_scenarios():
    a = [{"scenario": "s1", "score": 1.0}, {"scenario": "s2", "score": 2.0}]
    b = [{"scenario": "s2", "score": 1.0}, {"scenario": "s1", "score": 2.0}]
    np.testing.assert_array_equal(score_matrix([a, a]), [[1.0, 2.0], [1.0, 2.0]])
    with pytest.raises(ValueError, match="same scenarios"):
        score_matrix([a, b])


def test_evaluate_scores_a_group_of_runs_as_one_configuration(tmp_path, tiny_ppo_runs):
    out = tmp_path / "r.json"
    group = f"ppo={tiny_ppo_runs[0].parent}/*/model.zip"  # two seeds of a tiny fixture configuration
    args = [
        "--policy",
        f"{group},lqr",
        "--episodes",
        "4",
        "--json",
        str(out),
        "--no-progress",
        "--bootstrap-reps",
        "100",
    ]
    assert evaluate.main(args) == 0
    conf = json.loads(out.read_text())["configurations"]
    assert conf["ppo"]["runs"] == 2 and conf["ppo"]["scenarios"] == 4 and len(conf["ppo"]["members"]) == 2
    # P(better than LQR) is the pairs' count from the stored episodes: each run's scenario against LQR's
    pols = json.loads(out.read_text())["policies"]
    lqr = {e["scenario"]: e["score"] for e in pols["lqr"]["episodes"]}
    pairs = [(e["score"], lqr[e["scenario"]]) for m in conf["ppo"]["members"] for e in pols[m]["episodes"]]
    expected = np.mean([(s > r) + 0.5 * (s == r) for s, r in pairs])
    assert conf["ppo"]["p_improvement_over_lqr"] == pytest.approx(expected, abs=1e-12) and conf["lqr"]["runs"] == 1
    with pytest.raises(SystemExit) as exc:
        evaluate.main(["--policy", "ppo=nowhere/*.zip", "--no-progress"])
    assert exc.value.code == 2
