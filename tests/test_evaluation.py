"""Suites, metrics on known trajectories, the evaluate.py CLI and its outputs."""

import json
import math
import os
import time

import numpy as np
import pytest
from script_loader import ROOT, load_script

from fault_aircraft_env.agents import evaluate_cli as evaluate
from fault_aircraft_env.atomic import atomic_open, atomic_write_json
from fault_aircraft_env.env import FaultAircraftEnv
from fault_aircraft_env.evaluation import episode_metrics
from fault_aircraft_env.physics import PHYSICS_VERSION
from fault_aircraft_env.suites import (
    EVAL_SEED_MIN,
    HARD_FAILURES,
    HARD_START,
    HARD_TURBULENCE,
    HELD_OUT_SEED0,
    SEED_MAX,
    SUITE_NAMES,
    VALIDATION_SEED_MIN,
    VALIDATION_SUITES,
    SuiteError,
    build_suite,
    draw_suite,
    load_suite,
)
from fault_aircraft_env.suites import main as suites_main

SCALES = (50.0, 5.0, math.radians(10), math.radians(10), math.radians(2))


def _hist(n, **overrides):
    h = {k: np.zeros(n) for k in ("h_err", "V_err", "psi_err", "phi", "beta", "reward")}
    h["t"] = 0.05 * np.arange(1, n + 1)
    h["nz"] = np.ones(n)
    h["reward"] = np.ones(n)
    h["action"] = np.zeros((n, 6))
    h["positions"] = np.zeros((n + 1, 6))
    h.update(overrides)
    return h


def test_metrics_on_a_constant_error():
    n = 200  # 10 s at 20 Hz
    h = _hist(n, h_err=np.full(n, -10.0), action=np.full((n, 6), 0.5))
    m = episode_metrics(h, 0.05, n, onset_s=None, termination=None, scales=SCALES)
    assert m["ise_altitude"] == pytest.approx(100.0 * 10.0)  # e^2 T
    assert m["max_altitude_loss_m"] == pytest.approx(10.0)
    assert m["final_altitude_err_m"] == pytest.approx(10.0)
    assert m["nmae"] == pytest.approx((10.0 / 50.0) / 5)
    assert m["control_effort"] == pytest.approx(6 * 0.25 * 10.0)
    assert m["action_rate"] == 0.0  # a constant command
    flip = np.zeros((n, 6))
    flip[::2, 2] = 1.0  # the elevator command end to end and back every step, the rest held
    flip[1::2, 2] = -1.0
    m = episode_metrics(_hist(n, action=flip), 0.05, n, onset_s=None, termination=None, scales=SCALES)
    assert m["action_rate"] == pytest.approx(2.0 / 6)
    assert m["score"] == pytest.approx(100.0) and m["survived"] and m["termination"] == "time_limit"
    assert m["time_to_recover_s"] == pytest.approx(0.05)  # inside the 20 m band from the first step


def test_onset_elevator_offset_is_the_deflection_at_the_onset_less_the_start():
    """Elevator ramping 0.01 deg per 0.05 s step from a 4 deg trim: at an onset of 10 s (and of
    10.03 s, between decisions) it stood 200 steps, 2 deg, from its start. NaN without a
    failure, and when the flight ended before the onset."""
    n = 400
    pos = np.zeros((n + 1, 6))
    pos[:, 2] = np.radians(4.0 + 0.01 * np.arange(n + 1))
    for onset in (10.0, 10.03):
        m = episode_metrics(_hist(n, positions=pos), 0.05, n, onset_s=onset, termination=None, scales=SCALES)
        assert m["onset_elevator_offset_deg"] == pytest.approx(2.0, abs=1e-9)
    none = episode_metrics(_hist(n, positions=pos), 0.05, n, onset_s=None, termination=None, scales=SCALES)
    early = episode_metrics(_hist(50, positions=pos[:51]), 0.05, n, onset_s=10.0, termination="stall", scales=SCALES)
    assert math.isnan(none["onset_elevator_offset_deg"]) and math.isnan(early["onset_elevator_offset_deg"])


def test_time_to_recover_actuator_travel_and_crash():
    n = 400
    t = 0.05 * np.arange(1, n + 1)
    h_err = np.where(t < 13.0, -100.0, 5.0)  # outside the band until 13 s, failure at 10 s
    pos = np.zeros((n + 1, 6))
    pos[1:, 4] = np.radians(2.0)  # rudder steps 2 deg once
    pos[1:, 0] = 0.3
    m = episode_metrics(_hist(n, h_err=h_err, positions=pos), 0.05, n, onset_s=10.0, termination=None, scales=SCALES)
    assert m["time_to_recover_s"] == pytest.approx(3.0, abs=1e-9)
    assert m["surface_travel_deg"] == pytest.approx(2.0)
    assert m["throttle_travel"] == pytest.approx(0.3)
    crashed = episode_metrics(_hist(50, reward=np.ones(50)), 0.05, n, onset_s=1.0, termination="stall", scales=SCALES)
    assert crashed["score"] == 0.0 and not crashed["survived"] and math.isnan(crashed["time_to_recover_s"])
    assert crashed["termination"] == "stall"


def test_shipped_suites_are_what_the_generator_makes_and_seeds_are_disjoint():
    seeds = {}
    for name in SUITE_NAMES:
        shipped = load_suite(name)
        assert json.loads(json.dumps(build_suite(name))) == shipped
        seeds[name] = {sc["seed"] for sc in shipped["scenarios"]}
        validation = name in VALIDATION_SUITES.values()
        lo = VALIDATION_SEED_MIN if validation else EVAL_SEED_MIN
        hi = SEED_MAX if validation else VALIDATION_SEED_MIN
        assert all(lo <= s < hi for s in seeds[name])
    names = list(seeds)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not seeds[a] & seeds[b], (a, b)
    default = load_suite("default")
    assert len(default["scenarios"]) == 200
    strict = [sc["trimmable_at_condition"] for sc in default["scenarios"]]
    assert 0 < strict.count(False) < 100  # some need another speed, bank or a descent ...
    assert all(sc["recoverable"] for sc in default["scenarios"])  # ... and every one has it
    thesis = load_suite("thesis")
    assert thesis["env_kwargs"]["episode_s"] - 10.0 >= 90.0


def test_a_held_out_draw_is_drawn_as_its_suite_is_with_evaluation_seeds_nobody_else_uses(tmp_path):
    shipped = {sc["seed"] for name in SUITE_NAMES for sc in load_suite(name)["scenarios"]}
    out = tmp_path / "held.json"
    assert suites_main(["--draw", "hard", "--master-seed", "5", "--scenarios", "60", "--out", str(out)]) == 0
    suite = load_suite(out)  # the file passes the checks every suite file does
    assert suite == json.loads(json.dumps(draw_suite("hard", 60, 5)))  # the same draw from the same seed
    assert suite["name"] == "hard_draw5" and suite["version"] == load_suite("hard")["version"]
    assert suite["env_kwargs"] == load_suite("hard")["env_kwargs"]
    seeds = [sc["seed"] for sc in suite["scenarios"]]
    assert seeds == list(range(HELD_OUT_SEED0, HELD_OUT_SEED0 + 60))
    assert EVAL_SEED_MIN <= min(seeds) and max(seeds) < VALIDATION_SEED_MIN and not set(seeds) & shipped
    lo_h, hi_h = HARD_START["altitude_range_m"]
    lo_m, hi_m = HARD_START["mach_range"]
    kinds = set()
    for sc in suite["scenarios"]:
        assert lo_h <= sc["initial"]["altitude_m"] <= hi_h and lo_m <= sc["initial"]["mach"] <= hi_m
        assert sc["env_kwargs"]["turbulence"] in HARD_TURBULENCE
        parts = sc["failure"] if isinstance(sc["failure"], list) else [sc["failure"]]
        for f in parts:
            kinds.add(f["type"])
            if "angle_deg" in f:
                lo, hi = HARD_FAILURES["jam_range_deg"][f["type"][: -len("_jam")]]
                assert lo <= f["angle_deg"] <= hi
    assert kinds == set(HARD_FAILURES["failure_types"])  # 60 draws reach every failure type
    other = draw_suite("hard", 60, 6)
    assert [sc["initial"] for sc in other["scenarios"]] != [sc["initial"] for sc in suite["scenarios"]]
    damage = draw_suite("damage", 40, 5)  # one round of the damage suite's cells
    assert len(damage["scenarios"]) == 40 and damage["version"] == load_suite("damage")["version"]
    assert {sc["seed"] for sc in damage["scenarios"]} <= set(range(HELD_OUT_SEED0, HELD_OUT_SEED0 + 40))


@pytest.mark.parametrize(
    "args, message",
    [
        (("hardd", 10, 5), "draw like 'hardd': allowed is one of default, hard, damage"),
        (("hard", 0, 5), "scenarios = 0: allowed is an integer in [1, 10000]"),
        (("hard", 10.0, 5), "scenarios = 10.0: allowed is an integer"),
        (("damage", 50, 5), "scenarios = 50: a damage draw comes in whole rounds of its 40 cells"),
        (("hard", 10, -1), "master seed = -1: allowed is a non-negative integer"),
        (("hard", 10, True), "master seed = True: allowed is a non-negative integer"),
        (("hard", 10, 20261213), "master seed = 20261213 is the master seed of the shipped suite 'hard'"),
    ],
)
def test_a_bad_held_out_draw_is_refused_naming_the_value_and_what_is_allowed(args, message):
    with pytest.raises(SuiteError) as exc:
        draw_suite(*args)
    assert message in str(exc.value)


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--draw", "hard", "--master-seed", "5"], "--draw needs --master-seed S and --out FILE"),
        (["--draw", "hard", "--master-seed", "5", "--out", "NOWHERE/x.json"], "allowed is a file path in an existing"),
        (["--draw", "hard", "--master-seed", "777", "--out", "x.json"], "is the master seed of the shipped suite"),
        (["--master-seed", "5"], "--master-seed belongs to --draw"),
        (["--draw", "hard", "--master-seed", "5", "--out", "x.json", "--write"], "--draw writes one file"),
        (["--draw", "hard", "--master-seed", "5", "--out", "/proc/x.json"], "--out '/proc/x.json' cannot be written"),
    ],
)
def test_the_draw_command_refuses_bad_input_with_exit_2_and_writes_nothing(tmp_path, monkeypatch, capsys, argv, msg):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        suites_main(argv)
    assert exc.value.code == 2 and msg in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def _run(tmp_path, *args):
    out = tmp_path / "r.json"
    code = evaluate.main([*args, "--json", str(out), "--no-progress"])
    assert code == 0
    d = json.loads(out.read_text())
    d.pop("timing")
    d.pop("command")
    return d


def test_same_seed_same_json_and_workers_agree(tmp_path):
    args = ["--suite", "default", "--episodes", "3", "--policy", "none,lqr"]
    a = _run(tmp_path, *args)
    b = _run(tmp_path, *args)
    c = _run(tmp_path, *args, "--workers", "2")
    assert a == b == c
    lqr = a["policies"]["lqr"]
    assert set(lqr) == {"summary", "by_failure", "by_recoverability", "episodes"}
    ep = lqr["episodes"][0]
    assert {"scenario", "seed", "survived", "termination", "score", "nmae", "ise_altitude"} <= set(ep)


@pytest.mark.slow
def test_thesis_suite_survival_pattern(tmp_path):
    # the suite's pattern through evaluate.py; each controller's own flights of it are
    # test_baselines.py's (SDRE's alone would be most of this test's time)
    policies = "none,trim,lqr"
    d = _run(
        tmp_path, "--suite", "thesis", "--policy", policies, "--workers", "2", "--out", str(tmp_path / "o"), "--plots"
    )
    surv = {p: {e["scenario"]: e["survived"] for e in r["episodes"]} for p, r in d["policies"].items()}
    for case in ("engine_out_left", "engine_out_right", "rudder_jam_2deg"):
        assert not surv["none"][case]
        assert surv["trim"][case] and surv["lqr"][case]
    for case in ("elevator_jam_8deg", "elevator_jam_0deg"):
        assert surv["lqr"][case]
    none_eo = next(e for e in d["policies"]["none"]["episodes"] if e["scenario"] == "engine_out_left")
    assert none_eo["termination"] == "ground_impact"
    files = os.listdir(tmp_path / "o")
    assert {"results.json", "episodes.csv", "summary.png", "history_rudder_jam_2deg.png"} <= set(files)
    assert not [f for f in files if f.endswith(".tmp")]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--policy", "pid"],
            "unknown policy 'pid'; available: indi, indi_prot, lqr, lqr_soft_stab, mpc, none, pca, planner, sdre, trim",
        ),
        (["--policy", "runs/missing/model.zip"], "does not exist"),
        (["--failure", '{"type": "rudder_jam", "angle_deg": }'], "--failure is not valid JSON"),
        (["--failure", '{"type": "gremlins"}'], "failure type 'gremlins' is unknown"),
        (["--suite", "nightmare"], "unknown suite 'nightmare'"),
        # tracebacks found by testing from outside
        (["--failure", "null"], "--failure 'null': allowed is a failure object"),
        (["--failure", "[" * 50_000 + "]" * 50_000], "--failure is nested too deep to be a failure spec"),
        (["--failure", '{"type":"engine_out","engine":1.0}'], "engine = 1.0: allowed engines are 1 (left) and 2"),
        # damage specs (issue 28)
        (
            ["--failure", '{"type": "effectiveness_loss", "surface": "elevator", "effectiveness": 1.5}'],
            "effectiveness = 1.5: allowed is a number in [0, 1]",
        ),
        (["--failure", '{"type": "wing_tip_loss", "side": "up", "span_fraction": 0.2}'], "side = 'up': allowed"),
        (
            ["--failure", '{"type": "wing_tip_loss", "side": "left", "span_fraction": 0.9}'],
            "span_fraction = 0.9: allowed is a number in [0, 0.5]",
        ),
        (["--failure", '{"type": "icing", "eta": NaN}'], "eta = nan: allowed is a number in [0, 0.3]"),
        (
            ["--failure", '{"type": "rudder_jam", "angle_deg": 2}', "--without-failures"],
            "--failure and --without-failures contradict each other",
        ),
        # a dead Ray address once hung for minutes (issue 32)
        (["--backend", "ray", "--address", "127.0.0.1:1"], "cannot reach a Ray cluster at 127.0.0.1:1"),
    ],
)
def test_bad_input_is_rejected_clearly(args, message, capsys):
    assert evaluate.main([*args, "--no-progress"]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--policy", "sdre", "--baseline", "lqr"], "--baseline 'lqr' is not one of --policy (sdre)"),
        (["--plot-scenarios", "-1"], "--plot-scenarios -1: allowed is an integer >= 0"),
    ],
)
def test_options_that_would_be_ignored_are_refused(args, message, capsys):
    with pytest.raises(SystemExit) as exc:
        evaluate.main([*args, "--no-progress"])
    assert exc.value.code == 2 and message in capsys.readouterr().err


def test_the_console_script_is_named_as_it_was_run(monkeypatch, capsys):
    monkeypatch.setattr("sys.argv", ["fae-evaluate", "--help"])
    with pytest.raises(SystemExit):
        evaluate.main(None)
    assert capsys.readouterr().out.startswith("usage: fae-evaluate")


def test_a_negative_seed_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exc:
        evaluate.main(["--seed", "-1", "--no-progress"])
    assert exc.value.code == 2 and "-1 is outside [0, 2**32)" in capsys.readouterr().err


def _suite_file(tmp_path, **changes):
    suite = {"name": "mine", "version": 1, "scenarios": [{"id": "a", "seed": 5, "failure": {"type": "none"}}]}
    suite.update({k: v for k, v in changes.items() if k != "scenario"})
    suite["scenarios"][0].update(changes.get("scenario", {}))
    f = tmp_path / "suite.json"
    f.write_text(json.dumps(suite))
    return f


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"env_kwargs": {"colour": "red"}}, "unknown env setting(s) ['colour']"),
        ({"env_kwargs": [1, 2]}, "env_kwargs must be an object of env settings"),
        ({"scenario": {"env_kwargs": {"episode_s": "long"}}}, "episode_s = 'long' must be a number"),
        ({"scenario": {"failure": None}}, "has failure None; allowed: a failure object"),
        ({"scenario": {"id": "../../escape"}}, "has id '../../escape'; allowed: letters, digits"),
        ({"scenario": {"recoverable": "yes"}}, "scenario 'a' has recoverable = 'yes'; allowed: a bool"),
        # what only the aircraft refuses, refused before anything flies, naming the scenario
        (
            {"scenario": {"failure": {"type": "rudder_jam", "angle_deg": 89}}},
            "scenario 'a': options['failure']: rudder",
        ),
        (
            {"scenario": {"failure": [{"type": "icing", "eta": 0.1}] * 2}},
            "scenario 'a': options['failure']: two failures",
        ),
    ],
)
def test_bad_suite_files_exit_2_naming_the_problem(tmp_path, changes, message, capsys):
    suite = _suite_file(tmp_path, **changes)
    assert evaluate.main(["--policy", "none", "--suite", str(suite), "--no-progress"]) == 2
    assert message in capsys.readouterr().err


def test_unusable_outputs_fail_before_anything_flies(tmp_path, capsys):
    plain = tmp_path / "plain"
    plain.write_text("x")
    folder = tmp_path / "folder"
    folder.mkdir()
    for args, message in (
        (["--out", str(plain)], "--out"),
        (["--json", str(folder)], "--json"),
        (["--json", str(plain / "r.json")], "cannot be written"),
    ):
        t0 = time.perf_counter()
        assert evaluate.main(["--policy", "sdre", *args, "--no-progress"]) == 2
        assert message in capsys.readouterr().err and time.perf_counter() - t0 < 30  # 200 SDRE flights take minutes
    assert sorted(os.listdir(tmp_path)) == ["folder", "plain"] and not os.listdir(folder)


def test_results_and_episodes_are_replaced_as_a_pair_and_a_failed_write_keeps_what_was_flown(
    tmp_path, monkeypatch, capsys
):
    """A write that fails after flying (a disk filled since the check) replaces none of the
    outputs, --json included, and saves the results to a named fallback file instead."""
    from fault_aircraft_env.agents import evaluation

    out, doc = tmp_path / "o", tmp_path / "r.json"
    args = ["--policy", "none", "--episodes", "1", "--out", str(out), "--json", str(doc), "--no-progress"]
    assert evaluate.main(args) == 0
    before = {f: f.read_text() for f in (out / "results.json", out / "episodes.csv", doc)}

    def broken(_episodes):
        raise OSError("disk full")

    monkeypatch.setattr(evaluation, "csv_text", broken)
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert evaluate.main([*args, "--seed", "7"]) == 1
    err = capsys.readouterr().err
    assert {f: f.read_text() for f in before} == before and sorted(os.listdir(out)) == ["episodes.csv", "results.json"]
    (fallback,) = tmp_path.glob("evaluate-results-*.json")
    assert f"disk full; the results are in {fallback}" in err and err.count("\n") == 1
    flown = json.loads(fallback.read_text())  # the new flight (seed 7), not the old file's
    assert "none" in flown["policies"] and fallback.read_text() != before[doc]


@pytest.mark.slow
def test_workers_exit_when_the_evaluator_is_killed(tmp_path):
    import signal
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).parents[1]
    proc = subprocess.Popen(
        [sys.executable, str(root / "evaluate.py"), "--policy", "sdre", "--workers", "2", "--no-progress"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    def children():
        out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(proc.pid)], capture_output=True, text=True).stdout
        return [int(p) for p in out.split()]

    deadline = time.time() + 60
    while len(children()) < 2 and time.time() < deadline:
        time.sleep(0.2)
    kids = children()
    assert len(kids) >= 2
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 20
    alive = kids
    while alive and time.time() < deadline:
        time.sleep(0.5)
        alive = [k for k in kids if os.path.exists(f"/proc/{k}") and "Z" not in _state(k)]
    assert not alive, f"workers {alive} outlived their parent"


def _state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return "Z"


def test_corrupt_model_file(tmp_path, capsys):
    bad = tmp_path / "model.zip"
    bad.write_bytes(b"not a zip at all")
    assert evaluate.main(["--policy", str(bad), "--algo", "sac", "--no-progress"]) == 2
    assert "not an SB3 model" in capsys.readouterr().err


def test_adhoc_failure(tmp_path):
    d = _run(tmp_path, "--policy", "lqr", "--failure", '{"type": "rudder_jam", "angle_deg": -1.5, "onset_s": 5}')
    ep = d["policies"]["lqr"]["episodes"][0]
    assert ep["survived"] and ep["failure_type"] == "rudder_jam"


def test_atomic_write_leaves_old_file_and_no_partial(tmp_path):
    target = tmp_path / "results.json"
    atomic_write_json(target, {"v": 1})
    with pytest.raises(KeyboardInterrupt), atomic_open(target) as fh:
        fh.write('{"v": 2, "half')
        raise KeyboardInterrupt  # killed mid-write
    assert json.loads(target.read_text()) == {"v": 1}
    assert os.listdir(tmp_path) == ["results.json"]


def test_atomic_files_follow_the_umask(tmp_path):
    import stat

    target = tmp_path / "r.json"
    atomic_write_json(target, {})
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask


def _same(a, b, path=""):
    if isinstance(a, dict):
        assert set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            if k != "wall_time_s":  # the only field that may differ
                _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b), path
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b, equal_nan=True), path
    else:
        assert a == b, (path, a, b)


@pytest.mark.slow
@pytest.mark.parametrize(("suite_name", "n", "episode_s"), [("default", 6, 30.0), ("hard", 4, 25.0)])
def test_batched_evaluation_equals_the_per_episode_path(suite_name, n, episode_s):
    """Every row, metric and time history of the batched evaluator (one natively batched env,
    one predict per step for the batch) equals the per-episode path's exactly, for all four
    classical policies, with turbulence and sensor noise (hard) and across batch chunks."""
    from fault_aircraft_env import evaluation
    from fault_aircraft_env.agents.policies import policy_for_spec as make_policy
    from fault_aircraft_env.evaluation import run_suite

    suite = load_suite(suite_name)
    suite["scenarios"] = suite["scenarios"][:n]
    policies = ["none", "trim", "lqr", "sdre"]
    kw = {"env_overrides": {"episode_s": episode_s}, "history_for": 2}
    per_episode = run_suite(policies, suite, make_policy, batched=False, **kw)
    chunk = evaluation.BATCH_CHUNK_ONE_WORKER
    try:
        evaluation.BATCH_CHUNK_ONE_WORKER = 3  # several chunks per policy, interleaved with the others
        batched = run_suite(policies, suite, make_policy, **kw)
    finally:
        evaluation.BATCH_CHUNK_ONE_WORKER = chunk
    for p in policies:
        assert [r["scenario"] for r in batched[p]] == [sc["id"] for sc in suite["scenarios"]]
        for a, b in zip(batched[p], per_episode[p], strict=True):
            _same(a, b, f"{suite_name}:{p}:{a['scenario']}")


def _leaderboard():
    return load_script("scripts/leaderboard.py")


def test_leaderboard_records_its_commands_as_typed_at_the_repository_root(tmp_path):
    """The commands in leaderboard.json once named the zoo by this machine's absolute path."""
    lb = _leaderboard()
    assert lb._as_typed(f"sac={lb.ROOT}/agents/zoo/sac/s*/model.zip") == "sac=agents/zoo/sac/s*/model.zip"
    assert lb._as_typed(f"mine={tmp_path}/s*/model.zip") == f"mine={tmp_path}/s*/model.zip"  # outside: as given
    assert lb._as_typed("lqr") == "lqr"


def test_leaderboard_refuses_a_documented_configuration_the_manifest_lacks(tmp_path, monkeypatch, capsys):
    """Its rows come from the manifest: a configuration added to agents.zoo.CONFIGS without
    ``--select`` once went missing from a 24-minute leaderboard, silently."""
    from fault_aircraft_env.agents import zoo

    lb = _leaderboard()
    monkeypatch.setitem(zoo.CONFIGS, "sac_new", "a configuration not yet selected")
    with pytest.raises(SystemExit) as exc:
        lb.main(["--out", str(tmp_path / "lb")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert (
        "zoo configurations sac_new are documented" in err
        and "python -m fault_aircraft_env.agents.zoo --select sac_new first" in err
    )
    assert not (tmp_path / "lb").exists()


@pytest.mark.slow
def test_leaderboard_script_end_to_end(tmp_path, monkeypatch, tiny_ppo_runs):
    """The script scores every entry with evaluate.py's numbers, the same statistics for every
    row, from any folder (it once worked only from the repository's root), and one episode a
    suite has no interval to draw (which once crashed it after the flying)."""
    lb = _leaderboard()
    monkeypatch.setattr(lb, "_zoo_groups", dict)  # a tiny fixture group, not the zoo
    # the normalization's two anchors and one more: MPC's and SDRE's flights cost most of the
    # suite's time and are the evaluator's tests' to check, not the table's
    monkeypatch.setattr(lb, "CLASSICAL", ("none", "trim", "lqr"))
    runs = tiny_ppo_runs[0].parent  # two seeds of a tiny PPO
    out = tmp_path / "lb"
    monkeypatch.chdir(tmp_path)
    group = f"tiny={runs}/*/model.zip"
    argv = ["--out", str(out), "--suites", "thesis,hard", "--episodes", "2", "--workers", "1", "--group", group]
    from fault_aircraft_env import report

    reps, plot = [], report.plot_performance_profiles
    monkeypatch.setattr(
        report, "plot_performance_profiles", lambda *a, **k: reps.append(k.get("reps")) or plot(*a, **k)
    )
    assert lb.main([*argv, "--bootstrap-reps", "50"]) == 0
    assert reps == [50]  # the profiles' bands too (they once took 2000 whatever was asked)
    board = json.loads((out / "leaderboard.json").read_text())
    assert set(lb.CLASSICAL) | {"tiny"} == set(board["rows"])
    from fault_aircraft_env.ceiling import ceiling

    for suite in ("thesis", "hard"):  # the normalization's anchors, on every suite
        lqr, none = board["rows"]["lqr"]["suites"][suite], board["rows"]["none"]["suites"][suite]
        top = ceiling(suite, board["suite_versions"][suite])
        assert lqr["normalized_to"] == ("lqr" if top is None else "planner")
        hundred = lqr["score"] if top is None else top["planner"]["score"]  # the stored ceiling's, not this run's
        assert lqr["normalized"] == pytest.approx(100.0 * (lqr["score"] - none["score"]) / (hundred - none["score"]))
        assert none["normalized"] == pytest.approx(0.0)
        assert lqr["p_improvement_over_lqr"] is None
    lqr = board["rows"]["lqr"]["suites"]["thesis"]
    assert lqr["survival"] == 1.0 and lqr["survived"] == 2 and 0.0 <= lqr["action_rate"] < 0.01
    tiny = board["rows"]["tiny"]
    assert tiny["cost"]["runs"] == 2 and tiny["cost"]["env_steps"] >= 128 and tiny["cost"]["package_version"]
    assert len(tiny["cost"]["train_wall_total_s"]) == 2 and tiny["cost"]["resumed"] == [False, False]
    assert 0.0 <= tiny["suites"]["hard"]["p_improvement_over_lqr"] <= 1.0
    hard = [board["rows"][n]["suites"]["hard"]["normalized"] for n in board["rows"]]
    assert hard == sorted(hard, reverse=True)  # sorted by the hard suite
    # each suite's flights as one evaluate.py command that makes them again
    assert board["commands"]["hard"].startswith("python evaluate.py --suite hard --policy 'none,trim,lqr,")
    assert board["commands"]["hard"].endswith("--workers 1 --baseline '' --episodes 2")
    md = (out / "leaderboard.md").read_text()
    assert md.splitlines()[0].startswith("| policy | thesis: survived | hard: survival, normalized score |")
    assert "| `lqr` | 2/2 | " in md
    for png in ("leaderboard.png", "profiles_hard.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = f"intro\n{lb.START}\nold table\n{lb.END}\nrest\n"
    assert lb.replace_block(text, md) == f"intro\n{lb.START}\n{md}{lb.END}\nrest\n"


def test_leaderboard_refuses_bad_input_before_flying(tmp_path):
    lb = _leaderboard()
    with pytest.raises(SystemExit):  # a partial leaderboard never replaces the README's
        lb.main(["--out", str(tmp_path), "--readme", str(tmp_path / "R.md"), "--episodes", "2"])
    with pytest.raises(SystemExit):
        lb.main(["--out", str(tmp_path), "--suites", "moon"])
    (tmp_path / "afile").write_text("")
    with pytest.raises(SystemExit):
        lb.main(["--out", str(tmp_path / "afile")])
    with pytest.raises(SystemExit):
        lb.main(["--group", "x=/nowhere/*.zip"])


def test_survival_text_never_rounds_a_crash_away():
    """The leaderboard's, evaluate.py's and training's survival figures: 199 of 200 is not "100 %"."""
    from fault_aircraft_env.report import survival_text

    got = [survival_text(r) for r in (1.0, 0.997, 0.995, 0.94, 0.005, 0.0)]
    assert got == ["100 %", "99.7 %", "99.5 %", "94 %", "0.5 %", "0 %"]


def test_leaderboard_wall_time_is_the_median_run_and_marks_an_unknown_first_leg():
    lb = _leaderboard()

    def cell(last, total, resumed):
        return lb._wall({"cost": {"train_wall_s": last, "train_wall_total_s": total, "resumed": resumed}})

    assert cell([600.0, 1800.0, 1200.0], [600.0, 1800.0, 1200.0], [False] * 3) == "20 min"
    assert cell([600.0, 900.0], [1500.0, 1800.0], [True, True]) == "28 min"  # totals, not the last legs
    assert cell([600.0, 900.0], [None, None], [True, True]) == "12 min †"  # only the last legs are known
    assert cell([600.0, None], [600.0, None], [False, False]) == "-"
    assert lb._wall({"cost": None}) == "-"


def _board(lb, rows):
    return {"rows": rows, "groups": {}, "suites": list(lb.SUITES), "commands": {}, "suite_versions": {"hard": 3}}


def _row(normalized, residual=None, algo=None):
    cell = {
        "survival": 1.0,
        "survived": 6,
        "scenarios": 6,
        "score": 90.0,
        "score_ci95": [89.0, 91.0],
        "normalized": normalized,
        "normalized_ci95": [normalized - 1, normalized + 1],
        "iqm": 90.0,
        "p_improvement_over_lqr": 0.5,
        "action_rate": 0.001,
    }
    row = {"suites": dict.fromkeys(("thesis", "default", "hard", "damage", "frontier"), cell), "cost": None}
    if algo:
        row["cost"] = {"env_steps": 1e6, "runs": 5, "package_version": "0.4.0", "physics_version": "0.4"}
        row["config"] = {"algo": algo, "residual": residual, "task": "hard"}
    return row


def test_leaderboard_readme_table_is_one_row_per_family(tmp_path, monkeypatch):
    lb = _leaderboard()
    rows = {
        "res_ppo_a": _row(130.0, "lqr", "ppo"),
        "indi": _row(120.0),
        "res_ppo_b": _row(110.0, "lqr", "ppo"),
        "lqr": _row(100.0),
        "sdre": _row(90.0),
        "ppo": _row(50.0, None, "ppo"),
        "none": _row(0.0),
    }
    board = _board(lb, rows)
    assert lb.readme_rows(board) == ["res_ppo_a", "indi", "lqr", "ppo", "none"]  # best residual per algorithm
    assert lb._value(0.0) == 0.0 and lb._value(None) == -math.inf  # none's 0 is a score, not a missing one
    monkeypatch.setattr(lb, "build", lambda *a, **k: board)  # the suites' flying is tested above
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{lb.START}\nold\n{lb.END}\nrest\n")
    assert lb.main(["--out", str(tmp_path / "lb"), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "old" not in text and text.endswith("rest\n")
    assert "| `res_ppo_a` | 6/6 | 100 %, 130 [129, 131] |" in text and "`res_ppo_b`" not in text
    full = (tmp_path / "lb" / "leaderboard.md").read_text()
    assert "`res_ppo_b`" in full  # the full table has every row
    # each row says the physics it learned on, marked where it is not the physics it is flown on
    assert "| 0.4.0 | 0.4 * | 0.001 |" in full and f"| - | - | - | {PHYSICS_VERSION} | 0.001 |" in full
    assert (tmp_path / "docs/figures/leaderboard.png").is_file()
    readme.write_text("no markers\n")
    with pytest.raises(SystemExit):
        lb.main(["--out", str(tmp_path / "lb"), "--readme", str(readme)])


def test_learning_curve_plots_survival_in_percent_and_names_the_folders(tmp_path, monkeypatch):
    import csv

    import matplotlib.pyplot as plt

    module = load_script("scripts/learning_curve.py")
    runs = [ROOT / "agents/zoo/tqc/s0", ROOT / "agents/zoo/ppo/s0"]  # their eval.csv only
    out = tmp_path / "curve.png"
    argv = [*map(str, runs), "--metric", "survival", "--scenarios", "1", "--out", str(out)]
    assert module.main(argv) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ax = plt.gcf().axes[0]
    curves = [line for line in ax.get_lines() if len(line.get_xdata()) > 2]
    for run, line in zip(runs, curves, strict=True):
        rows = list(csv.DictReader((run / "eval.csv").open()))
        assert list(line.get_ydata()) == pytest.approx([100.0 * float(r["survival"]) for r in rows])
        assert line.get_label().endswith(run.parent.name)  # two seeds 0 from two configurations
    # a folder's colour is none of the reference lines' (matplotlib's C2 and C3 are within 0.3 in
    # RGB of the green and red lines; the residual-PPO figure drew its third folder in C2)
    from matplotlib.colors import to_rgb

    for folder in module._FOLDER_COLOURS:
        for reference in "krgmc":
            assert np.linalg.norm(np.subtract(to_rgb(folder), to_rgb(reference))) > 0.3, (folder, reference)
    plt.close("all")
    # a resumed leg names no exploration setting of its own (the resumed model's is what it used);
    # a task other than the default is named
    leg = ROOT / "agents/zoo/ppo_residual_lqr_soft_stab_hard/s0"
    assert module.main([str(leg), "--scenarios", "1", "--out", str(out)]) == 0
    (curve,) = [line for line in plt.gcf().axes[0].get_lines() if len(line.get_xdata()) > 2]
    assert curve.get_label() == "PPO residual on lqr_soft_stab, hard task, resumed (seed 0)"
    plt.close("all")
    # runs validated on different numbers of scenarios: LQR and SDRE lines for each number
    import shutil

    from fault_aircraft_env.agents.run_config import RunConfig

    copies = []
    for run, n in zip(runs, (2, 3), strict=True):  # the validation settings as config.json records them
        copy = tmp_path / run.parent.name / run.name
        copy.mkdir(parents=True)
        shutil.copy(run / "eval.csv", copy)
        RunConfig.read(run).replace(eval_scenarios=n).write(copy)
        copies.append(copy)
    assert module.main([*map(str, copies), "--out", str(out)]) == 0
    labels = [line.get_label() for line in plt.gcf().axes[0].get_lines() if len(line.get_xdata()) == 2]
    assert sorted(label.split(" (")[0] + label.split(",")[-1] for label in labels) == [
        "LQR 2 scenarios)",
        "LQR 3 scenarios)",
        "SDRE 2 scenarios)",
        "SDRE 3 scenarios)",
    ]
    plt.close("all")
    # a residual run on another base gets that base's line too, once
    configs = [
        RunConfig("ppo", residual=r, residual_scale=r and 0.1) for r in ("lqr_soft_stab", "lqr", "lqr_soft_stab", None)
    ]
    assert [name for name, _ in module._reference_lines(configs)] == ["lqr", "sdre", "lqr_soft_stab"]


# --- defects found from outside (issue 32) ------------------------------------------------------
@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda s: s["scenarios"][0].update(falure=s["scenarios"][0].pop("failure")), r"unknown key\(s\) \['falure'\]"),
        (lambda s: s["scenarios"][0].update(intial=s["scenarios"][0].pop("initial")), r"unknown key\(s\) \['intial'\]"),
        (lambda s: s.update(env_kwarg=s.pop("env_kwargs")), r"unknown key\(s\) \['env_kwarg'\]"),
        (lambda s: s.update(version=float("nan")), r"version = nan; allowed is an integer >= 1"),
    ],
)
def test_a_misspelt_suite_file_is_refused_not_flown(tmp_path, edit, message):
    """A misspelt "failure" once flew no failure from the thesis start and scored 100."""
    from fault_aircraft_env.suites import SuiteError, load_suite

    suite = json.loads(json.dumps(load_suite("thesis")))
    edit(suite)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(suite))
    with pytest.raises(SuiteError, match=message):
        load_suite(path)


@pytest.mark.slow
def test_ctrl_c_stops_a_parallel_evaluation_at_once_without_tracebacks():
    """Ctrl-C reaches the whole process group; the workers leave it to the parent, which kills
    the pool (it once waited 33-128 s for the running tasks and printed each worker's traceback)."""
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).parents[1]
    proc = subprocess.Popen(
        [sys.executable, str(root / "evaluate.py"), "--policy", "sdre", "--suite", "hard", "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    time.sleep(6)  # the workers are flying
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.time()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert time.time() - t0 < 10
    assert "Traceback" not in err and "interrupted; nothing was written" in err


def test_time_to_agent_is_where_full_survival_begins_and_holds(tmp_path):
    tta = load_script("scripts/time_to_agent.py")
    rows = "timesteps,score,survival,wall_s\n0,0,0,1\n50,9,1.0,60\n100,8,0.9,120\n150,9,1.0,180\n200,9,1.0,240\n"
    (tmp_path / "eval.csv").write_text(rows)
    assert tta.time_to_agent(tmp_path) == (150, 180.0)  # the first 100 % did not hold
    (tmp_path / "eval.csv").write_text(rows + "250,5,0.8,300\n")
    assert tta.time_to_agent(tmp_path) == (None, None)  # lost at the end: never an agent


def test_by_failure_pools_a_groups_runs_per_failure_type(tmp_path):
    mod = load_script("scripts/by_failure.py")

    def ep(kind, survived, score):
        return {"failure_type": kind, "survived": survived, "score": score}

    doc = {
        "policies": {
            "a/s0": {"episodes": [ep("icing", True, 80.0), ep("cg_shift", False, 0.0)]},
            "a/s1": {"episodes": [ep("icing", False, 0.0), ep("cg_shift", True, 60.0)]},
            "lqr": {"episodes": [ep("icing", True, 70.0), ep("cg_shift", True, 50.0)]},
        },
        "configurations": {"a": {"members": ["a/s0", "a/s1"]}},
    }
    table = mod.by_type(doc)
    assert table["a"] == {"cg_shift": (0.5, 30.0, 2), "icing": (0.5, 40.0, 2)}
    assert table["lqr"]["icing"] == (1.0, 70.0, 1) and set(table) == {"a", "lqr"}
    for run, values in (("a/s0", (1.0, math.nan)), ("a/s1", (3.0, 5.0))):
        for e, v in zip(doc["policies"][run]["episodes"], values, strict=True):
            e["onset_elevator_offset_deg"] = v
    means = mod.metric_by_type(doc, "onset_elevator_offset_deg")
    assert means["a"]["icing"][0] == 2.0 and means["a"]["icing"][3] == 2  # pooled over the two runs
    assert means["a"]["cg_shift"] == (5.0, 5.0, 5.0, 1)  # the NaN left out
    assert means["lqr"] == {}  # a file from before the metric
    runs = mod.metric_by_type(doc, "onset_elevator_offset_deg", per_run=True)
    assert set(runs) == {"a/s0", "a/s1", "lqr"} and runs["a/s1"]["icing"][0] == 3.0
    assert mod.by_type(doc, per_run=True)["a/s0"]["icing"] == (1.0, 80.0, 1)
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"policies": {"lqr": doc["policies"]["lqr"]}}))
    assert mod.main([str(old), "--metric", "onset_elevator_offset_deg"]) == 2  # said, not an empty table


def test_an_episodes_notes_leave_out_training_settings_that_only_drew_failures_and_starts():
    """A suite scenario gives its failure and start, so training on other failure types or
    ranges is no difference in what it flew; sensor noise is one."""
    from fault_aircraft_env.evaluation import _policy_notes

    class Agent:
        diagnostics = [{"indi": "allocating without dr"}]
        notes = {
            "env_differs_from_training": {
                "failure_types": {"trained": ["icing"], "evaluated": ["engine_out"]},
                "mach_range": {"trained": [0.35, 0.65], "evaluated": [0.3, 0.5]},
                "sensor_noise": {"trained": 0.01, "evaluated": 0.0},
            }
        }

    notes = _policy_notes(Agent(), 0)
    assert notes == {
        "indi": "allocating without dr",
        "env_differs_from_training": {"sensor_noise": {"trained": 0.01, "evaluated": 0.0}},
    }
    Agent.notes = {"env_differs_from_training": {"jam_range_deg": {"trained": {}, "evaluated": None}}}
    assert "env_differs_from_training" not in _policy_notes(Agent(), 0)


def test_versus_baseline_finds_what_each_policy_loses_and_saves_and_who_survives_the_baselines_losses(tmp_path, capsys):
    mod = load_script("scripts/versus_baseline.py")

    def eps(*rows):
        return {"episodes": [{"scenario": s, "survived": ok, "score": sc} for s, ok, sc in rows]}

    doc = {
        "policies": {
            "indi": eps(("a", True, 70.0), ("b", False, 0.0), ("c", False, 0.0), ("d", True, 60.0)),
            "x": eps(("a", True, 71.0), ("b", True, 50.0), ("c", False, 0.0), ("d", True, 57.0)),
            "y": eps(("a", False, 0.0), ("b", False, 0.0), ("c", False, 0.0), ("d", True, 62.0)),
        }
    }
    out = mod.compare(doc, "indi")
    assert out["policies"]["x"] == ([], ["b"], -1.0)  # the median of +1 and -3
    assert out["policies"]["y"] == (["a"], [], 2.0)
    # crashes 0: x is +1 (not above the margin), +50, 0 and -3; y -70, 0, 0 and +2
    assert out["margins"] == {"x": {"above": 1, "below": 1, "equal": 1}, "y": {"above": 1, "below": 1, "equal": 2}}
    assert out["baseline_lost"] == {"b": ["x"], "c": []}
    assert out["union"] == 0.75
    # the best of x and y per scenario, crashes 0: 71, 50, 0, 62 against 70, 0, 0, 60
    assert out["room"] == {
        "scenarios": 4,
        "best_mean": 45.75,
        "baseline_mean": 32.5,
        "above": 3,
        "above_margin": 2,  # a, by exactly 1, is not above the margin
        "p_better": 0.875,  # c ties, counting half
    }
    # the same policies from two files of one suite print the same; a file of another suite is refused
    doc |= {"suite": "hard", "suite_version": 3}
    first = doc | {"policies": {k: doc["policies"][k] for k in ("indi", "x")}}
    second = doc | {"policies": {k: doc["policies"][k] for k in ("indi", "y")}}
    (tmp_path / "r.json").write_text(json.dumps(doc))
    (tmp_path / "r1.json").write_text(json.dumps(first))
    (tmp_path / "r2.json").write_text(json.dumps(second))
    (tmp_path / "other.json").write_text(json.dumps(second | {"suite": "hard_without_failures"}))
    assert mod.main([str(tmp_path / "r.json"), "--baseline", "indi"]) == 0
    whole = capsys.readouterr().out
    assert "survival of all policies together: 75 %" in whole
    assert "  x: lost 0 [], saved 1 ['b'], median -1.00; above 1, below 1, equal 1\n" in whole
    assert "mean 45.8 against 32.5, above indi on 3 (by more than 1 on 2), P(better than indi) 0.88" in whole
    assert mod.main([str(tmp_path / "r1.json"), str(tmp_path / "r2.json"), "--baseline", "indi"]) == 0
    assert capsys.readouterr().out == whole
    (tmp_path / "bad.json").write_text("{")
    for argv, message in (
        ([str(tmp_path / "r.json"), "--baseline", "lqr"], "--baseline 'lqr': not in"),
        ([str(tmp_path / "bad.json"), "--baseline", "indi"], "not an evaluate.py --json file"),
        ([str(tmp_path / "r1.json"), str(tmp_path / "other.json"), "--baseline", "indi"], "not hard v3 as"),
    ):
        with pytest.raises(SystemExit):
            mod.main(argv)
        assert message in capsys.readouterr().err


def test_losses_lists_each_loss_with_how_soon_after_onset_it_ended_and_counts_them_by_type(tmp_path, capsys):
    mod = load_script("scripts/losses.py")
    jam = {"type": "elevator_jam", "angle_deg": -4.5, "onset_s": 10.0}
    pair = [{"type": "rudder_jam", "angle_deg": 6.0, "onset_s": 8.0}, {"type": "engine_out", "onset_s": 8.0}]
    steps = round(11.0 / mod.DT)  # an episode that ends 1 s after the jam
    keys = ("scenario", "failure", "recoverable", "survived", "steps", "termination")
    rows = (
        ("a", jam, True, False, steps, "stall"),
        ("b", pair, False, False, round(18.0 / mod.DT), "attitude"),
        ("c", jam, True, True, 1800, None),
    )
    episodes = [dict(zip(keys, row, strict=True)) for row in rows]
    lost = mod.losses(episodes)
    assert [r["scenario"] for r in lost] == ["a", "b"]
    assert lost[0]["after_onset_s"] == pytest.approx(1.0) and lost[1]["after_onset_s"] == pytest.approx(10.0)
    assert lost[1]["failure"] == "rudder_jam(6)+engine_out" and lost[1]["types"] == ["engine_out", "rudder_jam"]
    assert mod.summary(lost, 2.5) == [
        "2 losses",
        "  elevator_jam: 1 (1 ended within 2.5 s of the onset)",
        "  engine_out: 1 (0 ended within 2.5 s of the onset)",
        "  rudder_jam: 1 (0 ended within 2.5 s of the onset)",
        "  labelled unrecoverable: 1",
        "  ended by: stall 1, attitude 1",
    ]
    assert mod.summary(lost, 12.0)[2] == "  engine_out: 1 (1 ended within 12 s of the onset)"
    (tmp_path / "r.json").write_text(json.dumps({"policies": {"indi": {"episodes": episodes}}}))
    assert mod.main([str(tmp_path / "r.json")]) == 0
    assert "  a  elevator_jam(-4.5)  recoverable  ended 1.0 s after onset by stall\n" in capsys.readouterr().out
    episodes[0]["onset_elevator_offset_deg"] = 3.44  # a newer file: where the jammed elevator stood
    episodes[1]["onset_elevator_offset_deg"] = 1.0  # not an elevator jam: not printed
    (tmp_path / "r.json").write_text(json.dumps({"policies": {"indi": {"episodes": episodes}}}))
    assert mod.main([str(tmp_path / "r.json")]) == 0
    out = capsys.readouterr().out
    assert "by stall  (elevator +3.4 deg of its trim at the onset)\n" in out and out.count("of its trim") == 1
    # a configuration's name stands for each of its runs
    two = {"policies": {"r/s1": {"episodes": episodes}, "r/s2": {"episodes": episodes[2:]}, "lqr": {"episodes": []}}}
    two["configurations"] = {"r": {"members": ["r/s1", "r/s2"]}}
    (tmp_path / "g.json").write_text(json.dumps(two))
    assert mod.main([str(tmp_path / "g.json"), "--policy", "r"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("r/s1:\n") and "r/s2:\n0 losses\n" in out and "lqr:" not in out
    (tmp_path / "bad.json").write_text("{")
    for argv, message in (
        ([str(tmp_path / "r.json"), "--policy", "lqr"], "--policy lqr: not in the file; it has indi"),
        ([str(tmp_path / "g.json"), "--policy", "x"], "it has r/s1, r/s2, lqr, r (a configuration)"),
        ([str(tmp_path / "r.json"), "--within", "0"], "--within 0.0: allowed is a positive number"),
        ([str(tmp_path / "bad.json")], "not an evaluate.py --json file"),
    ):
        with pytest.raises(SystemExit):
            mod.main(argv)
        assert message in capsys.readouterr().err


def test_one_process_progress_moves_within_a_batch_and_adds_up():
    """With one worker a batch holds up to BATCH_CHUNK_ONE_WORKER episodes; its progress is
    reported as its steps go (a bar stood still for 200 episodes at a time), in whole
    episodes that add up to each policy's count exactly."""
    from fault_aircraft_env.agents.policies import policy_for_spec as make_policy
    from fault_aircraft_env.evaluation import run_suite

    suite = load_suite("default")
    suite["scenarios"] = suite["scenarios"][:8]
    calls: list[tuple[str, int]] = []
    run_suite(
        ["trim", "none"],
        suite,
        make_policy,
        env_overrides={"episode_s": 2.0},
        progress=lambda p, n: calls.append((p, n)),
    )
    for p in ("trim", "none"):
        counts = [n for q, n in calls if q == p]
        assert all(isinstance(n, int) and n > 0 for n in counts)
        assert sum(counts) == 8
        assert len(counts) == 8  # one scenario at a time: 8 episodes, 40 steps


def test_the_evaluation_api_is_what_the_command_prints_and_writes(tmp_path, capsys):
    """evaluate() is evaluate.py without the command line: the same results document (but for
    the timing and the command), the same printed table, the same files; bad input is refused
    naming it before anything flies."""
    from fault_aircraft_env.agents.evaluation import evaluate

    path = tmp_path / "cli.json"
    assert evaluate_cli_main(["--policy", "none,lqr", "--episodes", "2", "--json", str(path), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    cli = json.loads(path.read_text())
    result = evaluate("default", "none,lqr", episodes=2)
    doc = result.to_json()
    assert doc["policies"] == cli["policies"] and doc["suite_version"] == cli["suite_version"]
    table = result.table().split("\n")
    assert table[1:] == printed.split("\n")[1 : len(table)]  # the first line holds the wall time
    result.write(out=tmp_path / "api")
    assert json.loads((tmp_path / "api" / "results.json").read_text())["policies"] == cli["policies"]
    assert (tmp_path / "api" / "episodes.csv").read_bytes() == result.episodes_csv().encode()
    for kwargs, message in [
        ({"policies": "lqr", "baseline": "sdre"}, r"--baseline 'sdre' is not one of --policy \(lqr\)"),
        ({"policies": "nope"}, r"nope"),
        ({"episodes": 0}, r"--episodes 0 must be an integer >= 1"),
        ({"workers": "many"}, r"--workers 'many'"),
        ({"suite": "hardest"}, r"hardest"),
    ]:
        with pytest.raises(ValueError, match=message):
            evaluate(**{"policies": "lqr", **kwargs})


def evaluate_cli_main(argv):
    from fault_aircraft_env.agents.evaluate_cli import main

    return main(argv)


def test_the_group_table_names_its_baseline_or_says_there_is_none():
    from fault_aircraft_env.agents.evaluation import _format_configurations

    stats = {"a": {"runs": 2, "iqm": 1.0, "iqm_ci95": [0.5, 1.5], "mean": 1.0, "mean_ci95": [0.5, 1.5]}}
    stats["a"] |= {"p_improvement_over_lqr": 0.25, "p_improvement_over_lqr_ci95": [0.2, 0.3]}
    assert "P(improve over lqr)" in _format_configurations(stats, "lqr") and "0.25 [0.20, 0.30]" in (
        _format_configurations(stats, "lqr")
    )
    table = _format_configurations(stats, "")
    assert "over )" not in table and "no --baseline" in table and "0.25" not in table
    header = table.splitlines()[0]
    assert header.startswith("configuration") and "IQM [95 % CI]" in header and header.endswith("no --baseline")


def test_seed_ranking_by_survival_counts_the_models_validation_finds_clean(tmp_path, capsys):
    ranking = load_script("scripts/seed_ranking.py")

    def doc(survived):  # policy -> survived flags, one per scenario
        return {
            "policies": {
                name: {"episodes": [{"survived": s, "score": 50.0 * s} for s in flags]}
                for name, flags in survived.items()
            }
        }

    # a and b lose nothing of the validation suite's four; c loses its fourth, which the first
    # two scenarios do not see. On the test suite a is clean, b loses one, c loses one
    val = {"a": [1, 1, 1, 1], "b": [1, 1, 1, 1], "c": [1, 1, 1, 0]}
    test = {"a": [1, 1, 1], "b": [1, 0, 1], "c": [0, 1, 1]}
    (tmp_path / "v.json").write_text(json.dumps(doc(val)))
    (tmp_path / "t.json").write_text(json.dumps(doc(test)))
    argv = ["--validation-json", str(tmp_path / "v.json"), "--test-json", str(tmp_path / "t.json")]
    assert ranking.main([*argv, "--by", "survival", "--first", "2"]) == 0
    out = capsys.readouterr().out
    assert "first 2 of validation_hard: 3 of 3 lose none; of them 1 lose none of hard" in out
    assert "all of validation_hard: 2 of 3 lose none; of them 1 lose none of hard" in out


def test_offset_rejection_shifts_one_channel_within_the_box_and_refuses_bad_input(capsys):
    mod = load_script("scripts/offset_rejection.py")

    class Base:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.array([[0.0, 0.0, 0.9, -0.2, 0.0, 0.0]]), state

    action, _ = mod.Offset(Base(), mod.CHANNELS.index("de"), 0.4).predict(np.zeros((1, 28)))
    np.testing.assert_array_equal(action, [[0.0, 0.0, 1.0, -0.2, 0.0, 0.0]])  # 0.9 + 0.4, clipped
    action, _ = mod.Offset(Base(), mod.CHANNELS.index("da"), -0.4).predict(np.zeros((1, 28)))
    np.testing.assert_allclose(action, [[0.0, 0.0, 0.9, -0.6, 0.0, 0.0]])
    assert mod.offset_policy("indi+da@0.4", FaultAircraftEnv()).shift.tolist() == [0, 0, 0, 0.4, 0, 0]
    for argv, message in (
        (["--channels", "de,flap"], "channel 'flap': allowed dT1, dT2, de, da, dr, ih"),
        (
            ["--bases", "pid"],
            "base 'pid': allowed lqr, lqr_soft_stab, sdre, indi, indi_prot, mpc",
        ),
        (["--offset", "0"], "--offset 0.0: allowed a number in [-2, 0) or (0, 2]"),
    ):
        with pytest.raises(SystemExit):
            mod.main(argv)
        assert message in capsys.readouterr().err


def test_a_suite_without_its_failures_keeps_its_flight_and_loses_what_is_not_the_failures():
    """--without-failures takes out every failure and keeps the rest of each scenario: the
    env draws the same gusts and noise whether or not a failure is given, so a scenario lost
    before its failure's onset is lost at the same step, with the same score, without it.
    hard-005 is one: its start in severe turbulence stalls within a third of a second."""
    from fault_aircraft_env.agents.evaluation import evaluate, resolve_suite

    hard = load_suite("hard")
    bare = resolve_suite("hard", without_failures=True)
    assert bare["name"] == "hard_without_failures" and bare["version"] == hard["version"]
    assert load_suite("hard")["scenarios"] == hard["scenarios"]  # the shipped suite is untouched
    for sc, orig in zip(bare["scenarios"], hard["scenarios"], strict=True):
        assert sc["failure"] == {"type": "none"} and sc["recoverable"]
        labels = (
            "failure",
            "recoverable",
            "trimmable_at_condition",
            "recovery_trim",
            "unrecoverable_reason",
        )  # the failure's, gone with it
        assert {k: v for k, v in sc.items() if k not in labels} == {k: v for k, v in orig.items() if k not in labels}
    one = {**hard, "scenarios": [sc for sc in hard["scenarios"] if sc["id"] == "hard-005"]}
    onset = min(f["onset_s"] for f in one["scenarios"][0]["failure"])
    rows = [evaluate(one, "indi", without_failures=w).episodes["indi"][0] for w in (False, True)]
    assert rows[0]["termination"] == rows[1]["termination"] == "stall"
    assert rows[0]["steps"] * 0.05 < 0.5 < onset
    assert rows[1]["failure_type"] == "none" != rows[0]["failure_type"]
    same = ("steps", "return", "ise_airspeed", "peak_nz", "peak_sideslip_deg")
    assert {k: rows[0][k] for k in same} == {k: rows[1][k] for k in same}


def test_outputs_checked_up_front_by_making_a_file_there(tmp_path, capsys):
    """A virtual folder is refused before anything flies; a legal 255-character name, whose
    temporary file once got a name too long, is written."""
    assert evaluate.main(["--policy", "none", "--episodes", "1", "--json", "/proc/x.json", "--no-progress"]) == 2
    assert "--json '/proc/x.json' cannot be written" in capsys.readouterr().err
    long = tmp_path / ("r" * 250 + ".json")
    assert evaluate.main(["--policy", "none", "--episodes", "1", "--json", str(long), "--no-progress"]) == 0
    assert json.loads(long.read_text())["policies"] and os.listdir(tmp_path) == [long.name]


@pytest.mark.parametrize(("signal_name", "code"), [("KeyboardInterrupt", 130), ("_Terminated", 143)])
def test_an_interrupt_while_plotting_says_what_was_written_and_leaves_no_temporary_file(
    tmp_path, monkeypatch, capsys, signal_name, code
):
    from fault_aircraft_env import report
    from fault_aircraft_env.agents import evaluate_cli
    from fault_aircraft_env.atomic import atomic_open

    interrupt = KeyboardInterrupt if signal_name == "KeyboardInterrupt" else evaluate_cli._Terminated

    def stopped(path, *_args, **_kw):  # stopped half-way through writing a plot
        with atomic_open(path, "wb") as fh:
            fh.write(b"half a png")
            raise interrupt()

    monkeypatch.setattr(report, "plot_summary", stopped)
    out = tmp_path / "o"
    args = ["--policy", "none", "--episodes", "1", "--out", str(out), "--plots", "--no-progress"]
    assert evaluate.main(args) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "results.json" in err and "the plots were not" in err
    assert sorted(os.listdir(out)) == ["episodes.csv", "results.json"]


def _slow_identity(x):
    import time

    time.sleep(0.3)
    return x


def test_a_killed_worker_costs_only_its_units_which_are_run_again():
    """SIGKILL of a worker breaks its process pool; what was collected is kept and the rest is
    run again in a new pool, so the evaluation ends with every result once and in order."""
    import multiprocessing
    import signal

    from fault_aircraft_env.runners import run_in_pool

    got = []

    def collect(unit, result):
        got.append((unit, result))
        if len(got) == 2:  # a worker dies mid-run, as the OOM killer would end it
            os.kill(multiprocessing.active_children()[0].pid, signal.SIGKILL)

    units = list(range(8))
    run_in_pool(_slow_identity, units, units, collect, workers=2)
    assert got == [(u, u) for u in units]


def test_the_per_failure_table_names_a_groups_members_by_their_labels(tmp_path):
    """A ``NAME=GLOB`` group's members appear as NAME/sK, not as their full paths (lines of
    160 characters), and a group of one as its NAME."""
    from pathlib import Path

    from fault_aircraft_env.agents.evaluation import evaluate

    zoo = Path(__file__).parents[1] / "agents" / "zoo" / "ppo"
    res = evaluate(
        "default",
        {
            "mine": [str(zoo / "s0/model.zip"), str(zoo / "s1/model.zip")],
            "one": [str(zoo / "s2/model.zip")],
            "lqr": ["lqr"],
        },
        episodes=1,
    )
    rows = [line.split()[0] for line in res.table().splitlines()[3:] if line.strip() and "ALL" in line]
    assert rows == ["mine/s0", "mine/s1", "one", "lqr"]
    from fault_aircraft_env.agents.evaluation import _run_label

    assert _run_label("runs/crossq_20261225-110941_s4/best/model.zip") == "s4"  # a train.py run's best/
    assert _run_label("runs/sac_x_s12/checkpoints/step_100/model.zip") == "s12"
    assert max(len(line) for line in res.table().splitlines()[:12]) < 130


class _Undesignable:
    """A policy with no design for any scenario after the first step, as LQR had for a total
    hydraulic loss: it raises where the others fly."""

    def __init__(self, env):
        self.calls = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        if self.calls > 3:
            raise ValueError("no stabilising design with effectors ['dT1', 'dT2']")
        return np.zeros((*np.shape(obs)[:-1], 6), np.float32), state


def _make_with_undesignable(spec, env):
    from fault_aircraft_env.baselines import make_policy

    return _Undesignable(env) if spec == "broken" else make_policy(spec, env)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_policy_that_cannot_design_is_scored_a_loss_and_the_evaluation_goes_on(workers):
    from fault_aircraft_env.evaluation import POLICY_ERROR, run_suite
    from fault_aircraft_env.suites import load_suite

    suite = load_suite("default")
    suite["scenarios"] = suite["scenarios"][:3]
    rows = run_suite(["broken", "lqr"], suite, _make_with_undesignable, workers=workers)
    assert [r["termination"] for r in rows["broken"]] == [POLICY_ERROR] * 3
    assert all("no stabilising design" in r["policy_notes"]["error"] for r in rows["broken"])
    assert all(not r["survived"] and r["score"] == 0.0 for r in rows["broken"])
    assert [r["survived"] for r in rows["lqr"]] == [True] * 3


def test_every_classical_policy_flies_a_total_hydraulic_freeze_to_the_end():
    """All four surfaces frozen at onset: LQR's, lqr_soft_stab's and MPC's designs with the
    throttles alone fail, so each keeps the design it had and says so; nothing stops."""
    from fault_aircraft_env.agents.evaluation import evaluate

    frozen = [
        {"type": f"{s}_jam", "angle_deg": None, "onset_s": 5.0} for s in ("elevator", "aileron", "rudder", "stabilizer")
    ]
    res = evaluate("default", ["lqr", "lqr_soft_stab", "mpc", "sdre", "indi", "indi_prot", "trim"], failure=frozen)
    for spec in ("lqr", "lqr_soft_stab", "mpc"):
        (row,) = res.episodes[spec]
        assert "kept the design from before the detection" in row["policy_notes"]["fallback"], spec
    assert all(len(rows) == 1 for rows in res.episodes.values())


def test_label_check_lists_a_scenario_labelled_unrecoverable_that_a_policy_flies_through(tmp_path):
    from script_loader import load_script

    check = load_script("scripts/label_check.py")
    jam = {"type": "rudder_jam", "angle_deg": 5.0, "onset_s": 1.0}  # lost by none in about 5 s
    scenarios = [
        {"id": "mislabelled", "failure": jam, "seed": EVAL_SEED_MIN, "recoverable": False},
        {"id": "labelled", "failure": jam, "seed": EVAL_SEED_MIN + 1},
    ]
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"name": "s", "version": 1, "env_kwargs": {"episode_s": 15.0}, "scenarios": scenarios}))
    assert check.survived_unrecoverable(str(path), "none,lqr") == [("mislabelled", ["lqr"])]
    assert check.main(["--suite", str(path), "--policy", "none", "--workers", "1"]) == 0  # none flies nothing through
    assert check.main(["--suite", str(path), "--policy", "lqr", "--workers", "1"]) == 1


@pytest.mark.parametrize("name", ["frontier", "damage"])
def test_suite_labels_are_the_envs_own_for_the_aircraft_flown(name):
    """A suite's label is what the env's info says at the scenario's reset, on the aircraft
    drawn with its model mismatch (judged on the nominal aircraft instead, 7 frontier
    scenarios disagreed, among them one every classical policy flies through)."""
    suite = load_suite(name)
    for sc in suite["scenarios"]:
        env = FaultAircraftEnv(**suite["env_kwargs"] | sc.get("env_kwargs", {}))
        _, info = env.reset(seed=sc["seed"], options={"failure": sc["failure"], "initial": sc["initial"]})
        assert (info["recoverable"], info["trimmable_at_condition"]) == (
            sc["recoverable"],
            sc["trimmable_at_condition"],
        ), sc["id"]


def test_scores_read_on_the_ceiling_scale_where_a_suite_has_one(monkeypatch):
    import fault_aircraft_env.agents.evaluation as ev
    from fault_aircraft_env.ceiling import normalized

    top = {"none": {"score": 20.0}, "planner": {"score": 80.0, "survival_rate": 0.9}}
    assert normalized(20.0, top) == 0.0 and normalized(80.0, top) == 100.0 and normalized(50.0, top) == 50.0
    monkeypatch.setattr(ev, "ceiling", lambda suite, version: top if suite == "default" else None)
    res = ev.evaluate("default", "none,lqr", episodes=2, baseline="")
    doc = res.to_json()["ceiling"]
    for p in ("none", "lqr"):
        assert doc["normalized_score"][p] == pytest.approx(100.0 * (res.scored[p]["summary"]["score"] - 20.0) / 60.0)
    line = next(x for x in res.table().splitlines() if x.startswith("normalized score"))
    assert "planner 100: 80.0, 90% survival" in line and f"lqr {doc['normalized_score']['lqr']:.1f}" in line
    assert ev.evaluate("hard", "none", episodes=1, baseline="").to_json()["ceiling"] is None


def test_a_stored_ceiling_matches_its_suite_and_its_own_episodes():
    from importlib import resources

    folder = resources.files("fault_aircraft_env") / "data" / "ceiling"
    for ref in folder.iterdir() if folder.is_dir() else []:
        doc = json.loads(ref.read_text(encoding="utf-8"))
        suite = load_suite(doc["suite"])
        assert doc["suite_version"] == suite["version"], f"{ref.name}: regenerate it (scripts/ceiling.py)"
        episodes = doc["planner_episodes"]
        assert [e["scenario"] for e in episodes] == [sc["id"] for sc in suite["scenarios"]]
        assert doc["planner"]["score"] == pytest.approx(np.mean([e["score"] for e in episodes]))
        assert doc["planner"]["survival_rate"] == pytest.approx(np.mean([e["survived"] for e in episodes]))
        lost = [e["scenario"] for e in episodes if e["any_deployable_survived"] and not e["survived"]]
        assert doc["aim"]["survived_by_a_deployable_policy_lost_by_the_planner"] == lost


def test_every_classical_policy_flies_a_hydraulic_loss_to_the_end_of_the_evaluation():
    from fault_aircraft_env.agents.evaluation import evaluate as run
    from fault_aircraft_env.baselines import POLICIES, PRIVILEGED

    classical = ",".join(p for p in POLICIES if p not in PRIVILEGED)
    scenario = {"id": "h", "failure": {"type": "hydraulic_loss", "onset_s": 2.0}, "seed": EVAL_SEED_MIN}
    res = run({"name": "h", "version": 1, "env_kwargs": {"episode_s": 20.0}, "scenarios": [scenario]}, classical)
    assert set(res.episodes) == set(classical.split(","))
    rows = {p: r[0] for p, r in res.episodes.items()}
    assert all(r["termination"] != "policy_error" for r in rows.values())
    assert rows["pca"]["survived"] and rows["none"]["survived"]  # surfaces frozen at the trim leave a trim
    # a policy with no design for what is left says so and flies on with the design it had
    for p in ("lqr", "mpc"):  # only the throttles are left: no LQR design, so the cruise one flies on
        assert rows[p]["policy_notes"]["fallback"].endswith("kept the design from before the detection")
