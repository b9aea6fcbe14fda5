"""Score policies on a benchmark suite: the API behind ``evaluate.py``.

    from fault_aircraft_env.agents.evaluation import evaluate

    result = evaluate("hard", "lqr,indi,sac=runs/sac_*/best/model.zip")
    print(result.table())
    result.write(out="results/hard")  # results.json and episodes.csv, replaced as a pair
    doc = result.to_json()            # what results.json holds

A policy is a classical baseline's name (``none``, ``trim``, ``lqr``, ``sdre``, ``indi``,
``mpc``, ...), a trained model's ``.zip``, a shipped agent (``zoo:NAME``), or a group
``NAME=GLOB`` of runs (one per seed) scored as one configuration: its IQM and mean over runs
and scenarios with stratified-bootstrap intervals, and its probability of improvement over
``baseline`` (:mod:`fault_aircraft_env.statistics`). The episodes fly through
:func:`fault_aircraft_env.evaluation.run_suite`, in one process, worker processes or Ray
tasks, with the same rows for any of them.
"""

from __future__ import annotations

import glob
import json
import os
import platform
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fault_aircraft_env import __version__
from fault_aircraft_env.atomic import atomic_write_files
from fault_aircraft_env.baselines import PRIVILEGED, PolicyError
from fault_aircraft_env.ceiling import ceiling, normalized
from fault_aircraft_env.checks import short_repr
from fault_aircraft_env.evaluation import run_suite
from fault_aircraft_env.failures import FailureError, parse_failures
from fault_aircraft_env.physics import PHYSICS_VERSION
from fault_aircraft_env.provenance import git_commit
from fault_aircraft_env.report import csv_text, format_table, json_safe
from fault_aircraft_env.runners import check_ray_address
from fault_aircraft_env.statistics import score_policy
from fault_aircraft_env.suites import EVAL_SEED_MIN, SEED_LIMIT, THESIS_INIT, label_scenario, load_suite, validate_suite

from .policies import check_policy_spec, policy_for_spec

__all__ = ["CLASSICAL", "EvaluationResult", "auto_workers", "evaluate", "parse_policies", "resolve_suite"]

CLASSICAL = "none,trim,lqr,sdre"
WITHOUT_FAILURES_SUFFIX = "_without_failures"
# rough cost per aircraft-step, s, on this project's 2-core machines: the batched policies are
# cheap; SDRE solves a Riccati equation per aircraft and step
STEP_COST_S = {"sdre": 3e-4}
DEFAULT_STEP_COST_S = 2e-5
AUTO_PARALLEL_S = 20.0


def auto_workers(specs: Sequence[str], n_scenarios: int, episode_steps: int) -> int:
    """One process for short runs (a pool costs seconds to start); one per core for long ones."""
    est = n_scenarios * episode_steps * sum(STEP_COST_S.get(s, DEFAULT_STEP_COST_S) for s in specs)
    return max(1, usable_cores()) if est > AUTO_PARALLEL_S else 1


def _run_label(spec: str) -> str:
    """A model's run by its folder: ``sK`` for a zoo seed or a train.py run (``..._sK``, its
    ``best/`` included), else the folder's name."""
    folder = Path(spec).parent
    while folder.name in ("best", "checkpoints") or folder.name.startswith("step_"):
        folder = folder.parent
    match = re.search(r"(?:^|_)(s\d+)$", folder.name)
    return match.group(1) if match else folder.name


def usable_cores() -> int:
    """The cores this process may run on (its affinity where the OS has one, as Linux does;
    macOS and Windows have none, so all of them)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def parse_policies(policies: str | Sequence[str] | Mapping[str, Sequence[str]]) -> dict[str, list[str]]:
    """``{name: member specs}``: a comma-separated string or a list of specs, each a policy
    (its own group) or ``NAME=GLOB`` (every model file the glob matches); a mapping is taken
    as the groups themselves."""
    if isinstance(policies, Mapping):
        groups = {str(k): [str(m) for m in v] for k, v in policies.items()}
        if not groups or not all(groups.values()):
            raise PolicyError(f"policies = {policies!r}: every group needs at least one member")
        return groups
    items = [s.strip() for s in (policies.split(",") if isinstance(policies, str) else policies) if s.strip()]
    if not items:
        raise PolicyError("--policy is empty")
    groups = {}
    for item in items:
        if "=" in item:
            name, pattern = item.split("=", 1)
            members = sorted(glob.glob(pattern))
            if not name or not members:
                raise PolicyError(f"--policy {item!r}: NAME=GLOB needs a name and a glob that matches model files")
            groups[name] = members
        else:
            groups[item] = [item]
    return groups


def resolve_suite(
    suite: str | Path | Mapping[str, Any],
    failure: Any = None,
    seed: int | None = None,
    without_failures: bool = False,
) -> dict:
    """The suite to fly: a suite's name or JSON file, a loaded suite, or (``failure``: a failure
    object or list, or its JSON text) one ad-hoc scenario from the thesis start. ``seed``
    re-seeds scenario i with ``seed + i`` (turbulence and noise; failures and starts kept).

    ``without_failures``: every scenario with its failures and damage taken out, its start,
    settings and seed kept (the env draws every random number whether or not a failure is
    given, so the gusts and sensor noise are the same). It is the control experiment for a
    suite's losses: a scenario lost without its failure is lost to its start or its
    turbulence, not to the failure. The suite is renamed so that its results cannot pass for
    the suite's own."""
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_LIMIT):
        raise ValueError(f"--seed {seed!r}: seeds are integers in [0, 2**32)")
    if failure is not None:
        if without_failures:
            raise ValueError("--failure and --without-failures contradict each other; give one")
        return _adhoc_suite(failure, seed)
    doc = validate_suite(json.loads(json.dumps(suite))) if isinstance(suite, Mapping) else load_suite(str(suite))
    if without_failures:
        doc["name"] = f"{doc['name']}{WITHOUT_FAILURES_SUFFIX}"
        for sc in doc["scenarios"]:
            sc["failure"] = {"type": "none"}
            sc["recoverable"] = sc["trimmable_at_condition"] = True
            sc.pop("unrecoverable_reason", None)
            sc.pop("recovery_trim", None)
    if seed is not None:
        n = len(doc["scenarios"])
        if seed + n > SEED_LIMIT:
            raise ValueError(f"--seed {seed}: seed + {n} scenarios must stay below 2**32")
        for i, sc in enumerate(doc["scenarios"]):
            sc["seed"] = seed + i
    return doc


def _adhoc_suite(failure: Any, seed: int | None) -> dict:
    given = failure
    if isinstance(failure, str):
        try:
            failure = json.loads(failure)
        except json.JSONDecodeError as exc:
            raise FailureError(
                f"--failure is not valid JSON ({exc.msg} at column {exc.colno}): {short_repr(failure)}"
            ) from None
        except RecursionError:
            raise FailureError("--failure is nested too deep to be a failure spec") from None
    if not isinstance(failure, dict | list) or not failure:
        raise FailureError(
            f'--failure {given!r}: allowed is a failure object, e.g. {{"type": "rudder_jam", "angle_deg": 2}}, '
            'or a list of them ({"type": "none"} for no failure)'
        )
    parse_failures(failure)
    scenario = {
        "id": "adhoc",
        "failure": failure,
        "initial": dict(THESIS_INIT),
        "seed": EVAL_SEED_MIN if seed is None else seed,
    }
    return {"name": "adhoc", "version": 1, "env_kwargs": {}, "scenarios": [label_scenario(scenario, {})]}


@dataclass
class EvaluationResult:
    """What :func:`evaluate` flew and scored. ``episodes[policy]`` are the episode rows (with
    time histories under ``_history`` for the first ``history_for`` scenarios), ``scored[policy]``
    their summaries, ``configurations`` the statistics of the groups (None when every group is a
    single policy), ``matrices`` their (runs x scenarios) score matrices."""

    suite: dict[str, Any]
    groups: dict[str, list[str]]
    episodes: dict[str, list[dict]]
    scored: dict[str, dict[str, Any]]
    configurations: dict[str, dict[str, Any]] | None
    matrices: dict[str, Any] | None
    baseline: str
    bootstrap_reps: int
    wall_s: float
    workers: int
    backend: str
    command: str | None = None

    @property
    def specs(self) -> list[str]:
        return list(self.episodes)

    def to_json(self) -> dict[str, Any]:
        """The results document (``results.json``): the suite, provenance, every policy's summary
        and episodes, the groups' statistics, and the timing."""
        specs = self.specs
        doc = {
            "suite": self.suite["name"],
            "suite_version": self.suite["version"],
            "package_version": __version__,
            "physics_version": PHYSICS_VERSION,
            "commit": git_commit(),
            "command": self.command,
            "policies": {p: {**self.scored[p], "episodes": [_strip(r) for r in self.episodes[p]]} for p in specs},
            "ceiling": self.ceiling(),
            "configurations": None
            if self.configurations is None
            else {name: {"members": self.groups[name], **stats} for name, stats in self.configurations.items()},
            "timing": {
                "wall_time_s": self.wall_s,
                "workers": self.workers,
                "backend": self.backend,
                "machine": platform.platform(),
                "episode_wall_time_s": {p: sum(r["wall_time_s"] for r in self.episodes[p]) for p in specs},
            },
        }
        return json_safe(doc)

    def ceiling(self) -> dict[str, Any] | None:
        """The suite's ceiling (``fault_aircraft_env.ceiling``) and each policy's score on its
        scale (``none`` 0, ``planner`` 100), or None where the suite has no stored ceiling."""
        doc = ceiling(self.suite["name"], self.suite["version"])
        if doc is None:
            return None
        return {
            "none_score": doc["none"]["score"],
            "planner_score": doc["planner"]["score"],
            "planner_survival_rate": doc["planner"]["survival_rate"],
            "normalized_score": {p: normalized(s["summary"]["score"], doc) for p, s in self.scored.items()},
        }

    def episodes_csv(self) -> str:
        """One row per (policy, scenario) with every metric (``episodes.csv``)."""
        return csv_text(self.episodes)

    def labels(self) -> dict[str, str]:
        """A short name for each policy the tables show: its ``NAME=`` group's name, with the
        member's run folder (``NAME/s3``) where the group has several; classical policies and
        ungrouped paths keep their own."""
        out = {}
        for name, members in self.groups.items():
            for m in members:
                if m != name:
                    out[m] = name if len(members) == 1 else f"{name}/{_run_label(m)}"
        if len(set(out.values())) < len(out):  # two members alike by their folders: their paths, then
            return {}
        return out

    def table(self) -> str:
        """The report ``evaluate.py`` prints: a line on what flew, a row per policy and failure
        type, and the groups' statistics."""
        n_sc = len(next(iter(self.episodes.values()), []))
        where = "Ray" if self.backend == "ray" else f"{self.workers} worker(s)"
        lines = [
            f"suite {self.suite['name']} v{self.suite['version']}: {n_sc} scenarios x {len(self.specs)} policies, "
            f"{self.wall_s:.1f} s with {where}",
            format_table({_privileged_mark(self.labels().get(spec, spec)): s for spec, s in self.scored.items()}),
            "score: 100 x mean step reward over the episode, crashes 0; +- is the 95 % t-interval half-width; "
            "|da|: mean command change per step and channel (-1..1 units)",
        ]
        top = self.ceiling()
        if top is not None:
            scores = ", ".join(f"{self.labels().get(p, p)} {v:.1f}" for p, v in top["normalized_score"].items())
            lines.append(
                f"normalized score (none 0, planner 100: {top['planner_score']:.1f}, "
                f"{top['planner_survival_rate']:.0%} survival): {scores}"
            )
        if any(spec in PRIVILEGED for spec in self.scored):
            lines.append(f"{PRIVILEGED_MARK}: it knows the true state, failure and aircraft; not a deployable policy")
        if self.configurations is not None:
            lines.append(_format_configurations(self.configurations, self.baseline))
        return "\n".join(lines)

    def write(
        self,
        out: str | Path | None = None,
        json_path: str | Path | None = None,
        plots: bool = False,
        plot_scenarios: int = 12,
    ) -> None:
        """:meth:`write_results`, then with ``plots`` :meth:`write_plots` into ``out``."""
        self.write_results(out, json_path)
        if plots and out is not None:
            self.write_plots(out, plot_scenarios)

    def to_json_text(self) -> str:
        return json.dumps(self.to_json(), indent=2) + "\n"

    def write_results(self, out: str | Path | None = None, json_path: str | Path | None = None) -> None:
        """``out/results.json``, ``out/episodes.csv`` and the results document at ``json_path``,
        as one set: each is written in full beside its target first, and none is replaced unless
        all of them could be (an interruption or a full disk leaves the old ones)."""
        doc = self.to_json_text()
        files: dict[str | Path, str] = {}
        if out is not None:
            files |= {Path(out) / "results.json": doc, Path(out) / "episodes.csv": self.episodes_csv()}
        if json_path is not None:
            files[Path(json_path)] = doc
        if files:
            atomic_write_files(files)

    def write_plots(self, out: str | Path, plot_scenarios: int = 12) -> None:
        """The summary, time-history and performance-profile PNGs in ``out``, each atomically."""
        from fault_aircraft_env.report import plot_histories, plot_performance_profiles, plot_summary

        out = Path(out)
        plot_summary(out / "summary.png", self.scored)
        plot_histories(out, self.episodes, plot_scenarios)
        if self.matrices is not None:
            plot_performance_profiles(out / "performance_profiles.png", self.matrices, reps=self.bootstrap_reps)


def evaluate(
    suite: str | Path | Mapping[str, Any] = "default",
    policies: str | Sequence[str] | Mapping[str, Sequence[str]] = CLASSICAL,
    *,
    episodes: int | None = None,
    seed: int | None = None,
    failure: Any = None,
    without_failures: bool = False,
    workers: int | str = 1,
    backend: str = "process",
    address: str | None = None,
    baseline: str | None = None,
    bootstrap_reps: int = 2000,
    algo: str | None = None,
    trust_model: bool = False,
    history_for: int = 0,
    progress: Callable[[str, int], None] | None = None,
    command: str | None = None,
) -> EvaluationResult:
    """Fly every policy through the suite's scenarios (the first ``episodes``) and score them.

    ``suite``, ``failure``/``seed`` and ``without_failures``: see :func:`resolve_suite`; ``policies``: see
    :func:`parse_policies`. ``baseline``: the policy the groups are compared with (default
    ``lqr`` when it is among them; ``""`` for none, which skips the pairwise bootstrap).
    ``workers``: processes (an integer or its text), or ``"auto"`` (one per core for long runs); ``backend="ray"`` runs
    on Ray (``address``: a cluster). ``progress(policy, n)`` is called as n more episodes of
    ``policy`` finish. Every input is checked before anything flies; a bad one raises a
    ValueError (PolicyError, SuiteError, FailureError) naming it.
    """
    groups = parse_policies(policies)
    baseline, workers = _checked_run(groups, baseline, bootstrap_reps, episodes, workers, backend, address)
    specs = list(dict.fromkeys(m for members in groups.values() for m in members))
    for s in specs:
        check_policy_spec(s, algo, trust_model)
    doc = resolve_suite(suite, failure, seed, without_failures)
    n_sc = len(doc["scenarios"][:episodes])
    if workers == "auto":
        from fault_aircraft_env.task import TaskConfig

        workers = auto_workers(specs, n_sc, TaskConfig.from_kwargs(doc.get("env_kwargs", {})).episode_steps)
    import functools
    import time

    from threadpoolctl import threadpool_limits

    t0 = time.perf_counter()
    with threadpool_limits(1):  # small matrices: BLAS threads only contend (workers pin their own)
        flown = run_suite(
            specs,
            doc,
            functools.partial(policy_for_spec, algo=algo, trust_model=trust_model),
            workers=int(workers),
            episodes=episodes,
            history_for=history_for,
            progress=progress,
            backend=backend,
            address=address,
        )
    wall = time.perf_counter() - t0
    scored = {p: score_policy(rows) for p, rows in flown.items()}
    matrices, configurations = _group_statistics(groups, flown, baseline, bootstrap_reps)
    return EvaluationResult(
        suite={"name": doc["name"], "version": doc["version"]},
        groups=groups,
        episodes=flown,
        scored=scored,
        configurations=configurations,
        matrices=matrices,
        baseline=baseline,
        bootstrap_reps=bootstrap_reps,
        wall_s=wall,
        workers=int(workers),
        backend=backend,
        command=command,
    )


def _checked_run(groups, baseline, bootstrap_reps, episodes, workers, backend, address) -> tuple[str, int | str]:
    """:func:`evaluate`'s run settings, each checked (a ValueError names it): the baseline
    (``lqr`` where it flies, else none) and the workers as given on a command line or here."""
    if baseline is None:
        baseline = "lqr" if "lqr" in groups else ""
    elif baseline and baseline not in groups:
        raise ValueError(
            f"--baseline {baseline!r} is not one of --policy ({', '.join(groups)}); name one of them, or ''"
        )
    if isinstance(bootstrap_reps, bool) or not isinstance(bootstrap_reps, int) or bootstrap_reps < 10:
        raise ValueError(f"--bootstrap-reps {bootstrap_reps!r} must be an integer >= 10")
    if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1):
        raise ValueError(f"--episodes {episodes!r} must be an integer >= 1")
    if isinstance(workers, str) and workers != "auto" and workers.strip().isdigit():  # as a command line gives it
        workers = int(workers)
    if workers != "auto" and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"--workers {workers!r}: allowed is auto or an integer >= 1")
    if backend not in ("process", "ray"):
        raise ValueError(f"--backend {backend!r}: allowed process or ray")
    if backend == "ray":  # a dead address fails now, not after minutes of Ray's retries
        check_ray_address(address or os.environ.get("RAY_ADDRESS"))
    return baseline, workers


def _group_statistics(groups, flown, baseline: str, reps: int):
    """Per NAME=GLOB group, its score matrix over runs and scenarios and its statistics against
    the baseline; (None, None) where every group is one policy."""
    if not any(len(m) > 1 or m != [name] for name, m in groups.items()):
        return None, None
    from fault_aircraft_env.statistics import configuration_statistics, score_matrix

    matrices = {name: score_matrix([flown[m] for m in members]) for name, members in groups.items()}
    return matrices, configuration_statistics(matrices, baseline=baseline if baseline in groups else None, reps=reps)


PRIVILEGED_MARK = "(privileged)"


def _privileged_mark(label: str) -> str:
    return f"{label} {PRIVILEGED_MARK}" if label in PRIVILEGED else label


def _format_configurations(stats: dict, baseline: str) -> str:
    key = f"p_improvement_over_{baseline}"
    lines = [
        f"{'configuration':30s} {'runs':>4s}  {'IQM [95 % CI]':>22s}  {'mean [95 % CI]':>22s}  "
        + (f"P(improve over {baseline})" if baseline else "P(improve): no --baseline"),
        "-" * 110,
    ]
    for name, s in stats.items():
        p = f"{s[key]:.2f} [{s[key + '_ci95'][0]:.2f}, {s[key + '_ci95'][1]:.2f}]" if key in s else "-"
        lines.append(
            f"{name[:30]:30s} {s['runs']:4d}  {s['iqm']:6.1f} [{s['iqm_ci95'][0]:5.1f}, {s['iqm_ci95'][1]:5.1f}]"
            f"  {s['mean']:6.1f} [{s['mean_ci95'][0]:5.1f}, {s['mean_ci95'][1]:5.1f}]  {p}"
        )
    lines.append("over seeds (runs) and scenarios; stratified bootstrap 95 % intervals (rliable, Agarwal et al. 2021)")
    return "\n".join(lines)


def _strip(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.startswith("_") and k != "wall_time_s"}
