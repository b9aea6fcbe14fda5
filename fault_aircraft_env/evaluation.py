"""Rollouts and metrics for the seeded benchmark suites (their statistics: :mod:`fault_aircraft_env.statistics`).

Policy-agnostic: a policy is named by a string and built by a ``make_policy(spec, env)``
callable that the caller supplies (``evaluate.py`` passes one that knows the classical
baselines and SB3 models). One episode per (policy, scenario), each on its own env
seeded by the scenario, with a fresh policy, so results do not depend on the order
or the process an episode runs in: ``workers=1`` and ``workers=N`` agree exactly.

Metrics per episode (errors against the pre-failure references; angles in degrees):

- ``survived`` (reached the time limit) and ``termination`` ("time_limit" or the reason);
- ``score``: 100 x the mean step reward over the full episode, 0 if it crashed; the
  headline score of a policy is the mean over episodes (crashes count as 0);
- ``return``: the sum of rewards (a crash adds the crash penalty);
- ``max_altitude_loss_m``; ``final_altitude_err_m``, ``final_airspeed_err_m_s``,
  ``final_heading_err_deg``, ``final_sideslip_deg`` (absolute, at the last step);
- ``ise_altitude`` (m^2 s), ``ise_airspeed`` (m^2 s^-1), ``ise_heading``, ``ise_sideslip``
  (deg^2 s): the thesis' integral squared error (eq. 5.36), per tracked signal;
- ``nmae``: the normalised mean absolute error of the TU Delft fault-tolerant SAC papers
  (Dally & van Kampen 2022), the mean over altitude, airspeed, heading, bank and
  sideslip of MAE / normaliser. They normalise by each reference signal's range; our
  references are constant (range 0), so the normaliser is the reward scale of the
  signal (50 m, 5 m/s, 10 deg, 10 deg, 2 deg). Comparable in spirit, not in value;
- ``control_effort``: the integral of the squared normalised action (sum over channels, s);
- ``surface_travel_deg`` (elevator + aileron + rudder + stabilizer) and
  ``throttle_travel`` (both engines): total actuator travel;
- ``action_rate``: the mean change of the command per step, ``mean_t,k |a_t,k - a_(t-1),k|``
  over the six channels (clipped to [-1, 1]) and the steps after the first: the error of the
  reward's smoothness term before it saturates at 0.05. A smooth controller stays near 0;
  one that flips a channel end to end every step scores 2/6 per channel;
- ``time_to_recover_s``: time after onset from which all of ``|h err| <= 20 m``,
  ``|V err| <= 2 m/s``, ``|heading err| <= 2 deg``, ``|bank| <= 5 deg``, ``|sideslip| <= 2 deg`` hold
  to the end (NaN if never, or if the episode crashed);
- ``peak_sideslip_deg``, ``peak_bank_deg``, ``peak_nz``, ``min_nz``;
- ``onset_elevator_offset_deg``: the elevator's deflection at the first failure's onset less
  its deflection at the start (the trim; positive trailing-edge down): an elevator jam's step
  is the jam angle less the deflection at the onset, so the cruise configuration a policy
  chose sets how hard a jam hits (NaN without a failure, or if the flight ended before it).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .env import FaultAircraftEnv
from .failures import DAMAGE_TYPES
from .runners import run_in_pool, run_on_ray
from .statistics import METRICS, aggregate, score_policy
from .task import TaskConfig
from .task_config import DRAW_ONLY_KEYS

__all__ = [
    "METRICS",
    "POLICY_ERROR",
    "RECOVERY_BAND",
    "aggregate",
    "episode_metrics",
    "failure_label",
    "failure_parts",
    "run_suite",
    "score_policy",
]

#: the termination of an episode whose policy raised a ValueError (a design it could not make for
#: what the failure left): scored as a loss, the reason in ``policy_notes["error"]``
POLICY_ERROR = "policy_error"
RECOVERY_BAND = {"altitude_m": 20.0, "airspeed_m_s": 2.0, "heading_deg": 2.0, "bank_deg": 5.0, "sideslip_deg": 2.0}


def failure_parts(failure: Any) -> list[dict[str, Any]]:
    """A scenario's or episode record's failure spec as a list of its parts: a combined failure
    is a list already, a single one becomes a list of one."""
    return failure if isinstance(failure, list) else [failure]


def failure_label(failure: Any) -> str:
    """'none', the failure type, or 'combined' for several failures; a damage's type when the
    failures hold damage, alone or with a detected failure (the damage suite's grouping)."""
    specs = failure_parts(failure)
    kinds = [f.get("type", "none") for f in specs if f.get("type", "none") != "none"]
    damage = [k for k in kinds if k in DAMAGE_TYPES]
    if damage:
        return damage[0] if len(damage) == 1 else "combined"
    return "none" if not kinds else (kinds[0] if len(kinds) == 1 else "combined")


def episode_metrics(
    hist: dict[str, np.ndarray],
    dt: float,
    episode_steps: int,
    onset_s: float | None,
    termination: str | None,
    scales: Sequence[float],
) -> dict[str, Any]:
    """Metrics of one episode from its history (see the module docstring).

    ``hist`` holds per-step arrays after each step: ``t``, ``h_err`` (m), ``V_err`` (m/s),
    ``psi_err``, ``phi``, ``beta`` (rad), ``nz``, ``reward``, ``action`` (n, 6) and
    ``positions`` (n + 1, 6, including the start; throttle ratio and rad).
    ``scales``: normalisers of h, V, psi, phi, beta for nMAE (SI, rad).
    """
    t = np.asarray(hist["t"], float)
    h, V, psi = (np.asarray(hist[k], float) for k in ("h_err", "V_err", "psi_err"))
    phi, beta, nz = (np.asarray(hist[k], float) for k in ("phi", "beta", "nz"))
    r = np.asarray(hist["reward"], float)
    a = np.asarray(hist["action"], float)
    pos = np.asarray(hist["positions"], float)
    survived = termination is None
    deg = math.degrees
    out: dict[str, Any] = {
        "survived": survived,
        "termination": "time_limit" if survived else termination,
        "steps": int(t.size),
        "return": float(r.sum()),
        "score": float(100.0 * r.sum() / episode_steps) if survived else 0.0,
        "max_altitude_loss_m": float(max(0.0, -h.min())) if h.size else 0.0,
        "final_altitude_err_m": float(abs(h[-1])),
        "final_airspeed_err_m_s": float(abs(V[-1])),
        "final_heading_err_deg": deg(abs(psi[-1])),
        "final_sideslip_deg": deg(abs(beta[-1])),
        "ise_altitude": float(np.sum(h**2) * dt),
        "ise_airspeed": float(np.sum(V**2) * dt),
        "ise_heading": float(np.sum(np.degrees(psi) ** 2) * dt),
        "ise_sideslip": float(np.sum(np.degrees(beta) ** 2) * dt),
        "nmae": float(np.mean([np.mean(np.abs(e)) / s for e, s in zip((h, V, psi, phi, beta), scales, strict=True)])),
        "control_effort": float(np.sum(a**2) * dt),
        "surface_travel_deg": deg(float(np.abs(np.diff(pos[:, 2:], axis=0)).sum())),
        "throttle_travel": float(np.abs(np.diff(pos[:, :2], axis=0)).sum()),
        "action_rate": float(np.abs(np.diff(a, axis=0)).mean()) if len(a) > 1 else 0.0,
        "peak_sideslip_deg": deg(float(np.abs(beta).max())),
        "peak_bank_deg": deg(float(np.abs(phi).max())),
        "peak_nz": float(nz.max()),
        "min_nz": float(nz.min()),
        "onset_elevator_offset_deg": math.nan,
    }
    if onset_s is not None and t.size * dt >= onset_s:  # the flight reached the onset, so j <= t.size
        j = int(round(onset_s / dt, 9))  # pos[j]: the position at t = j dt <= onset
        out["onset_elevator_offset_deg"] = deg(float(pos[j, 2] - pos[0, 2]))
    b = RECOVERY_BAND
    inside = (
        (np.abs(h) <= b["altitude_m"])
        & (np.abs(V) <= b["airspeed_m_s"])
        & (np.abs(np.degrees(psi)) <= b["heading_deg"])
        & (np.abs(np.degrees(phi)) <= b["bank_deg"])
        & (np.abs(np.degrees(beta)) <= b["sideslip_deg"])
    )
    t0 = 0.0 if onset_s is None else onset_s
    ttr = math.nan
    if survived and inside[-1]:
        outside = np.flatnonzero(~inside)
        first = 0 if outside.size == 0 else outside[-1] + 1
        t_in = t[first] if first < t.size else t[-1]
        ttr = max(0.0, float(t_in - t0))
    out["time_to_recover_s"] = ttr
    return out


def _scenario_env_kwargs(suite: dict[str, Any], scenario: dict[str, Any], extra: dict[str, Any] | None):
    kw = dict(suite.get("env_kwargs", {}))
    kw.update(scenario.get("env_kwargs", {}))
    kw.update(extra or {})
    return kw


def _run_one(task: tuple) -> dict[str, Any]:
    policy_spec, scenario, env_kwargs, make_policy, keep_history = task
    env = FaultAircraftEnv(**env_kwargs)
    policy = make_policy(policy_spec, env)
    cfg: TaskConfig = env.config
    options = {"failure": scenario["failure"], "initial": scenario["initial"]}
    obs, info = env.reset(seed=int(scenario["seed"]), options=options)
    ref = info["reference"]
    keys = ("t", "h_err", "V_err", "psi_err", "phi", "beta", "nz", "reward")
    hist: dict[str, list] = {k: [] for k in keys}
    hist["action"] = []
    hist["positions"] = [info["effectors"].copy()]
    hist["x"] = [info["state"].copy()]
    hist["alpha"] = [info["alpha"]]
    start = True
    termination = None
    t0 = time.perf_counter()
    error = None
    for _ in range(cfg.episode_steps):
        try:
            action, _ = policy.predict(obs, episode_start=np.array([start]), deterministic=True)
        except ValueError as exc:  # a policy that cannot act here (no design): its loss, not the run's end
            termination, error = POLICY_ERROR, f"{type(exc).__name__}: {exc}"
            break
        start = False
        obs, r, terminated, truncated, info = env.step(action)
        x = info["state"]
        hist["t"].append(info["t"])
        hist["h_err"].append(x[11] - ref["altitude_m"])
        hist["V_err"].append(info["airspeed"] - ref["airspeed_m_s"])
        hist["psi_err"].append((x[8] - ref["heading"] + math.pi) % (2 * math.pi) - math.pi)
        hist["phi"].append(x[6])
        hist["beta"].append(info["beta"])
        hist["nz"].append(info["nz"])
        hist["reward"].append(r)
        hist["action"].append(np.clip(np.asarray(action, float), -1, 1))
        hist["positions"].append(info["effectors"].copy())
        hist["x"].append(x.copy())
        hist["alpha"].append(info["alpha"])
        if terminated:
            termination = info["termination"]
            break
        if truncated:
            break
    row = _episode_row(scenario, cfg, hist, termination, info["failure"], info["recoverable"], policy, 0)
    if error is not None:
        row["policy_notes"]["error"] = error
    row["wall_time_s"] = time.perf_counter() - t0
    if keep_history:
        row["_history"] = _history(hist)
    return row


def _history(hist: dict[str, list]) -> dict[str, np.ndarray]:
    return {
        "t": np.concatenate([[0.0], hist["t"]]),
        "x": np.array(hist["x"]),
        "u": np.array(hist["positions"]),
        "alpha": np.array(hist["alpha"]),
    }


def _episode_row(scenario, cfg: TaskConfig, hist, termination, failure, recoverable, policy, i: int) -> dict[str, Any]:
    """One episode's result row from its history (the same for the per-episode and batch paths)."""
    onsets = [f["onset_s"] for f in failure]
    scales = (
        cfg.altitude_scale_m,
        cfg.airspeed_scale_m_s,
        math.radians(cfg.heading_scale_deg),
        math.radians(cfg.bank_scale_deg),
        math.radians(cfg.sideslip_scale_deg),
    )
    m = episode_metrics(hist, cfg.dt, cfg.episode_steps, min(onsets) if onsets else None, termination, scales)
    return {
        "scenario": scenario["id"],
        "failure_type": failure_label(scenario["failure"]),
        "failure": scenario["failure"],
        "initial": scenario["initial"],
        "seed": int(scenario["seed"]),
        "recoverable": bool(scenario.get("recoverable", recoverable)),
        "model_uncertainty": cfg.model_uncertainty,
        **m,
        "policy_notes": _policy_notes(policy, i),
    }


def _run_batch(task: tuple, on_step: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Fly one policy through scenarios that share their env settings, all at once: one
    natively batched env (autoreset disabled) and one ``predict`` per step for the batch.
    Sub-env i equals the single env of scenario i bit for bit, and a policy acts on each
    row of its batch as on a single observation, so every row equals :func:`_run_one`'s.
    ``on_step(k, steps)`` (in-process only) is called after step k of the episode's steps."""
    import numba

    from .vector_env import FaultAircraftVectorEnv

    policy_spec, scenarios, env_kwargs, make_policy, keep_history, kernel_threads = task
    n = len(scenarios)
    threads = numba.get_num_threads()
    # one thread when workers run side by side: the kernel's threads would only fight the other
    # workers for the cores. Alone in its process the policy and the kernel take turns, so the
    # kernel may use them all.
    numba.set_num_threads(min(kernel_threads, threads))
    try:
        t0 = time.perf_counter()
        venv = FaultAircraftVectorEnv(n, autoreset_mode="Disabled", **env_kwargs)
        cfg: TaskConfig = venv.config
        policy = make_policy(policy_spec, venv)
        options = {"envs": [{"failure": sc["failure"], "initial": sc["initial"]} for sc in scenarios]}
        obs, info = venv.reset(seed=[int(sc["seed"]) for sc in scenarios], options=options)
        ref = venv.task.REF.copy()
        flown = _fly_batch(policy, venv, obs, info, cfg.episode_steps, on_step)
        wall = (time.perf_counter() - t0) / n
        return _batch_rows(scenarios, cfg, venv, policy, ref, flown, wall, keep_history)
    finally:
        numba.set_num_threads(threads)


def _fly_batch(policy, venv, obs, info, steps: int, on_step) -> dict[str, Any]:
    """Fly the batch to the episodes' end: every step's histories, each flight's length and
    how it ended, and the error of a policy that could not act."""
    n = obs.shape[0]
    X = np.empty((steps + 1, n, 12))
    POS = np.empty((steps + 1, n, 6))
    ALPHA = np.empty((steps + 1, n))
    T, V, BETA, NZ, REW = (np.empty((steps, n)) for _ in range(5))
    ACT = np.empty((steps, n, 6))
    X[0], POS[0], ALPHA[0] = info["state"], info["effectors"], info["alpha"]
    length = np.full(n, steps)
    termination: list[str | None] = [None] * n
    alive = np.ones(n, dtype=bool)
    start = np.ones(n, dtype=bool)
    errors: dict[int, str] = {}
    for k in range(steps):
        try:
            action, _ = policy.predict(obs, episode_start=start, deterministic=True)
        except ValueError as exc:  # a policy that cannot act here (no design): its loss, not the run's end
            for i in np.flatnonzero(alive).tolist():
                termination[i], errors[i] = POLICY_ERROR, f"{type(exc).__name__}: {exc}"
            length[alive] = k
            alive[:] = False
            break
        start[:] = False
        obs, r, terminated, truncated, info = venv.step(action)
        T[k], V[k], BETA[k], NZ[k], REW[k] = info["t"], info["airspeed"], info["beta"], info["nz"], r
        ACT[k] = np.clip(np.asarray(action, float), -1, 1)
        X[k + 1], POS[k + 1], ALPHA[k + 1] = info["state"], info["effectors"], info["alpha"]
        ended = alive & (terminated | truncated)
        for j in np.flatnonzero(ended & terminated):
            termination[j] = str(info["termination"][j])
        length[ended] = k + 1
        alive &= ~ended
        if on_step is not None:
            on_step(k + 1, steps)
        if not alive.any():
            break
    return {
        "X": X,
        "POS": POS,
        "ALPHA": ALPHA,
        "T": T,
        "V": V,
        "BETA": BETA,
        "NZ": NZ,
        "REW": REW,
        "ACT": ACT,
        "length": length,
        "termination": termination,
        "errors": errors,
    }


def _batch_rows(scenarios, cfg: TaskConfig, venv, policy, ref, f: dict[str, Any], wall: float, keep_history):
    """Each scenario's episode row from its batch's histories (:func:`_fly_batch`)."""
    rows = []
    for i, sc in enumerate(scenarios):
        m = int(f["length"][i])
        x = f["X"][1 : m + 1, i]
        hist = {
            "t": f["T"][:m, i],
            "h_err": x[:, 11] - ref[i, 0],
            "V_err": f["V"][:m, i] - ref[i, 1],
            "psi_err": (x[:, 8] - ref[i, 2] + math.pi) % (2 * math.pi) - math.pi,
            "phi": x[:, 6],
            "beta": f["BETA"][:m, i],
            "nz": f["NZ"][:m, i],
            "reward": f["REW"][:m, i],
            "action": f["ACT"][:m, i],
            "positions": f["POS"][: m + 1, i],
            "x": f["X"][: m + 1, i],
            "alpha": f["ALPHA"][: m + 1, i],
        }
        failure = venv.task.failure_specs[i]
        row = _episode_row(sc, cfg, hist, f["termination"][i], failure, venv.task.recoverable[i], policy, i)
        if i in f["errors"]:
            row["policy_notes"]["error"] = f["errors"][i]
        row["wall_time_s"] = wall
        if keep_history[i]:
            row["_history"] = _history(hist)
        rows.append(row)
    return rows


def _policy_notes(policy, i: int = 0) -> dict[str, Any]:
    """What a policy reports about env i's episode (its ``diagnostics[i]``) and about
    itself (its ``notes``, e.g. how the env differs from the one it was trained in; not in
    what only draws failures and starts, which every suite scenario gives)."""
    diag = getattr(policy, "diagnostics", None)
    notes = (dict(diag[i]) if diag else {}) | dict(getattr(policy, "notes", {}))
    differs = {k: v for k, v in notes.get("env_differs_from_training", {}).items() if k not in DRAW_ONLY_KEYS}
    notes.pop("env_differs_from_training", None)
    return notes | ({"env_differs_from_training": differs} if differs else {})


BATCH_CHUNK = 50  # scenarios per batch among workers: large enough to amortise a step, small enough to share out
BATCH_CHUNK_ONE_WORKER = 200  # in one process nothing is shared out: bigger batches amortise the per-step Python


def _work(policy_specs, scenarios, kwargs, make_policy, history_for: int, batched: bool, one_process: bool):
    """run_suite's units of work, ``(policy, [scenario indices])`` policy after policy within
    each chunk of scenarios that share their env settings, each unit's task and the function
    that flies it."""
    if batched:
        import numba

        groups: dict[str, list[int]] = {}
        for j, kw in enumerate(kwargs):
            groups.setdefault(json.dumps(kw, sort_keys=True, default=str), []).append(j)
        size = BATCH_CHUNK_ONE_WORKER if one_process else BATCH_CHUNK
        chunks = [idx[c : c + size] for idx in groups.values() for c in range(0, len(idx), size)]
        kernel_threads = numba.get_num_threads() if one_process else 1
    else:
        chunks = [[j] for j in range(len(scenarios))]
    units = [(spec, chunk) for chunk in chunks for spec in policy_specs]
    if batched:
        tasks: list[tuple[Any, ...]] = [
            (spec, [scenarios[j] for j in c], kwargs[c[0]], make_policy, [j < history_for for j in c], kernel_threads)
            for spec, c in units
        ]
        return units, tasks, _run_batch
    tasks = [(spec, scenarios[c[0]], kwargs[c[0]], make_policy, c[0] < history_for) for spec, c in units]
    return units, tasks, _run_one


def run_suite(
    policy_specs: Sequence[str],
    suite: dict[str, Any],
    make_policy: Callable[[str, Any], Any],
    workers: int = 1,
    episodes: int | None = None,
    env_overrides: dict[str, Any] | None = None,
    history_for: int = 0,
    progress: Callable[[str, int], None] | None = None,
    batched: bool = True,
    backend: str = "process",
    address: str | None = None,
) -> dict[str, list[dict]]:
    """Fly every policy through the suite's scenarios (the first ``episodes`` of them).

    Returns ``{policy: [episode rows]}`` in scenario order. ``history_for``: keep the
    time histories of the first that many scenarios (for plots; under ``_history``).
    ``make_policy`` must be picklable (a module-level function) when ``workers`` > 1.
    ``progress(policy, n)`` is called as n more episodes of ``policy`` finish.

    ``batched`` (default) flies scenarios that share their env settings together through the
    natively batched env, up to ``BATCH_CHUNK`` at a time (``BATCH_CHUNK_ONE_WORKER`` in one
    process), and the policy acts on the whole
    batch; the rows equal those of the per-episode path (``batched=False``: one single env
    and one fresh policy per episode) exactly, which the tests check. Work is handed out
    policy after policy within each chunk of scenarios, so what is done at any time is a fair
    sample of the whole, and a progress estimate from it holds.

    ``backend="ray"`` hands the same units of work to Ray tasks instead of local processes
    (``workers`` is then Ray's to decide): a local Ray instance, or the cluster at
    ``address`` (or ``RAY_ADDRESS``). The rows are the same as with one process.
    """
    if backend not in ("process", "ray"):
        raise ValueError(f"backend = {backend!r}: allowed 'process' or 'ray'")
    if workers < 1:
        raise ValueError(f"workers = {workers!r} must be >= 1")
    scenarios = suite["scenarios"][: episodes if episodes is not None else None]
    kwargs = [_scenario_env_kwargs(suite, sc, env_overrides) for sc in scenarios]
    one_process = backend == "process" and workers == 1
    units, tasks, fn = _work(policy_specs, scenarios, kwargs, make_policy, history_for, batched, one_process)
    out: dict[str, list[dict | None]] = {spec: [None] * len(scenarios) for spec in policy_specs}
    reported: dict[tuple[str, int], int] = {}  # episodes of a unit already reported while it flew

    def collect(unit, result) -> None:
        spec, chunk = unit
        rows = result if batched else [result]
        for j, row in zip(chunk, rows, strict=True):
            out[spec][j] = row
        left = len(chunk) - reported.pop((spec, chunk[0]), 0)
        if progress and left:
            progress(spec, left)

    def flying(unit) -> Callable[[int, int], None] | None:
        """In one process a unit is a batch of up to BATCH_CHUNK_ONE_WORKER episodes: report its
        share of them as its steps go, or a progress bar stands still for the whole batch."""
        if not (batched and progress):
            return None
        spec, chunk = unit
        key = (spec, chunk[0])

        def on_step(k: int, steps: int) -> None:
            n = len(chunk) * k // steps
            if n > reported.get(key, 0):
                progress(spec, n - reported.get(key, 0))
                reported[key] = n

        return on_step

    if backend == "ray":
        run_on_ray(fn, units, tasks, collect, address)
    elif workers == 1:
        for unit, task in zip(units, tasks, strict=True):
            on_step = flying(unit)
            collect(unit, fn(task) if on_step is None else _run_batch(task, on_step))
    else:
        run_in_pool(fn, units, tasks, collect, workers)
    return {spec: [r for r in rows if r is not None] for spec, rows in out.items()}
