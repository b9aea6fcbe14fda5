"""The model zoo: the trained agents the documentation reports, one folder per configuration.

``agents/zoo/NAME/sK/`` holds seed K of configuration NAME as ``train.py`` wrote it
(``model.zip``, ``config.json``, ``normalization.json``, ``eval.csv``), and
``agents/zoo/manifest.json`` describes each configuration: env id, algorithm and library,
task, residual base, the package and physics versions and commit it was trained on, a hash of its
hyperparameters, the sha256 of every file, each seed's validation result, the seed chosen
on it (``default_seed``), and its per-suite results from the leaderboard.

``load_agent("zoo:NAME")`` (or ``--policy zoo:NAME``) loads the chosen seed,
``zoo:NAME/sK`` a given one; the file's sha256 is checked against the manifest first. The
manifest ships in the package; the model files live in the repository (``agents/zoo``), not
in the wheel. They are read from the folder given as ``zoo=`` (or the ``FAE_ZOO`` environment
variable), else from the package's own folder, which in a checkout is the repository's.

``python -m fault_aircraft_env.agents.zoo --select`` flies every seed through its task's validation suite
(``validation``, ``validation_hard`` or ``validation_damage``: never an evaluation suite) and
chooses the one that survives the most, then scores the most; ``python -m fault_aircraft_env.agents.zoo``
alone rewrites the manifest from the folders and the stored selection, and with ``--leaderboard
docs/generated/leaderboard.json`` carries the leaderboard's results (the repository's command).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fault_aircraft_env.atomic import atomic_write_json
from fault_aircraft_env.baselines import PolicyError
from fault_aircraft_env.physics import physics_of

from .errors import ConfigError
from .run_config import RunConfig
from .zoo_manifest import MANIFEST, SCHEMA, ZOO, _sha256, load_manifest, resolve

__all__ = ["CONFIGS", "MANIFEST", "ZOO", "build_manifest", "load_manifest", "resolve"]

# the configurations the documentation reports: name -> what it is
CONFIGS: dict[str, str] = {
    "ppo": "PPO on the default task (agents/hyperparams/ppo.yml: CAPS smoothing)",
    "sac": "SAC on the default task with SBX: what python train.py --algo sac trains (sac.yml), best/",
    "tqc": "TQC on the default task with SBX: tqc.yml as it is (CAPS in JAX), 0.6M steps",
    "ppo_residual_lqr_soft_stab_hard": "residual PPO on lqr_soft_stab, hard task, 16M steps (8M resumed for 8M more)",
    "sac_residual_lqr_hard": "residual SAC on lqr at scale 0.3, hard task, 0.6M steps",
    "ppo_residual_lqr_soft_stab_damage": "residual PPO on lqr_soft_stab, damage task, 4M steps",
    "ppo_residual_indi_hard": "residual PPO on indi, hard task, 4M steps",
}


def _run_config(seed: Path) -> RunConfig:
    """A seed folder's config.json, read and checked as loading reads it."""
    cfg = RunConfig.read(seed)
    if cfg is None:
        raise ConfigError(f"zoo seed {str(seed)!r} has no config.json beside its model.zip")
    return cfg


def _seeds(folder: Path) -> list[Path]:
    return sorted((p for p in folder.glob("s*") if (p / "model.zip").is_file()), key=lambda p: int(p.name[1:]))


def _hyperparams_hash(cfg: RunConfig) -> str:
    return hashlib.sha256(json.dumps(cfg.identity(), sort_keys=True).encode()).hexdigest()[:16]


def _selection(entry: dict[str, Any] | None) -> dict[str, Any]:
    return {s: v["validation"] for s, v in (entry or {}).get("seeds", {}).items() if v.get("validation")}


def build_manifest(
    zoo: Path = ZOO,
    configs: dict[str, str] | None = None,
    selection: dict[str, dict[str, Any]] | None = None,
    leaderboard: Path | None = None,
) -> dict[str, Any]:
    """The manifest of the folders under ``zoo`` (see the module docstring). ``selection``:
    per configuration, per seed, ``{"suite", "score", "survival"}``; without one, the stored
    manifest's is kept. ``leaderboard``: a ``leaderboard.json`` whose per-suite results each
    configuration carries (``scripts/leaderboard.py`` writes it)."""
    configs = CONFIGS if configs is None else configs
    old = load_manifest(zoo)["configs"] if (zoo / "manifest.json").is_file() else {}
    board = json.loads(leaderboard.read_text())["rows"] if leaderboard is not None and leaderboard.is_file() else {}
    out: dict[str, Any] = {}
    for name, description in configs.items():
        seeds = _seeds(zoo / name)
        if not seeds:
            raise ConfigError(f"zoo configuration {name!r}: no seed folder with a model.zip under {zoo / name}")
        cfgs = {s.name: _run_config(s) for s in seeds}
        first = cfgs[seeds[0].name]
        hashes = {_hyperparams_hash(c) for c in cfgs.values()}
        if len(hashes) > 1:
            raise ConfigError(f"zoo configuration {name!r}: its seeds were trained with different settings")
        chosen = (selection or {}).get(name) or _selection(old.get(name))
        entry_seeds = {}
        for s in seeds:
            files = {f.name: _sha256(f) for f in sorted(s.iterdir()) if f.is_file()}
            entry_seeds[s.name] = {
                "seed": cfgs[s.name].seed,
                "files": files,
                "timesteps": cfgs[s.name].timesteps_done,
                "validation": chosen.get(s.name),
            }
        scored = {s: v for s, v in chosen.items() if s in entry_seeds}
        # as a run's own final selection chooses (agents/selection.py): what survives most, then scores most
        default = max(scored, key=lambda s: (scored[s]["survival"], scored[s]["score"])) if scored else seeds[0].name
        versions = sorted({c.package_version for c in cfgs.values()}, key=str)
        physics = sorted({str(physics_of(c.physics_version, c.package_version)) for c in cfgs.values()})
        out[name] = {
            "description": description,
            "env_id": first.env_id,
            "algo": first.algo,
            "lib": first.lib,
            "task": first.task,
            "residual": first.residual,
            "residual_scale": first.residual_scale,
            "package_version": versions[0] if len(versions) == 1 else versions,
            "physics_version": physics[0] if len(physics) == 1 else physics,
            "commit": sorted({str(c.commit) for c in cfgs.values()}),
            "hyperparams_sha256": hashes.pop(),
            "timesteps": max(int(c.run_timesteps or 0) for c in cfgs.values()),
            "default_seed": default,
            "selected_on": next(iter(scored.values()))["suite"] if scored else None,
            "seeds": entry_seeds,
            "results": (board.get(name) or {}).get("suites"),
        }
    return {"schema": SCHEMA, "configs": out}


def _summaries(doc: dict[str, Any], seeds: list[Path]) -> dict[str, dict[str, Any]]:
    """Each seed's summary in an evaluate.py result, its policy named by the seed or by its
    model file's path."""
    out = {}
    for s in seeds:
        for key, p in doc["policies"].items():
            if key == s.name or key.endswith(f"/{s.name}/model.zip"):
                out[s.name] = p["summary"]
        if s.name not in out:
            raise ConfigError(f"the validation results hold no policy for seed {s.name} ({s})")
    return out


def select(
    zoo: Path = ZOO,
    names: Sequence[str] | None = None,
    workers: str = "auto",
    results: dict[str, Path] | None = None,
) -> dict[str, dict[str, Any]]:
    """Fly every seed of each configuration through its task's validation suite, or read an
    earlier ``evaluate.py --json`` of them on it (``results``: name -> file)."""
    from fault_aircraft_env.agents.evaluation import evaluate
    from fault_aircraft_env.suites import VALIDATION_SUITES, load_suite

    out: dict[str, dict[str, Any]] = {}
    for name in names or CONFIGS:
        seeds = _seeds(zoo / name)
        task = _run_config(seeds[0]).task
        suite = VALIDATION_SUITES[task]
        given = (results or {}).get(name)
        want = load_suite(suite)
        if given is not None:
            doc = json.loads(Path(given).read_text())
            n = len(want["scenarios"])
            if doc.get("suite") != suite or doc.get("suite_version") != want["version"]:
                raise ConfigError(f"{given}: results of {doc.get('suite')!r}, not {suite} v{want['version']}")
            if any(len(p["episodes"]) != n for p in doc["policies"].values()):
                raise ConfigError(f"{given}: not every policy flew all {n} scenarios of {suite}")
        else:
            policy = ",".join(f"{s.name}={s / 'model.zip'}" for s in seeds)
            doc = evaluate(suite, policy, workers=workers).to_json()
        summaries = _summaries(doc, seeds)
        out[name] = {}
        for s in seeds:
            summary = summaries[s.name]
            out[name][s.name] = {
                "suite": suite,
                "suite_version": want["version"],
                "score": round(float(summary["score"]), 3),
                "survival": round(float(summary["survival_rate"]), 4),
            }
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m fault_aircraft_env.agents.zoo", description="Write the model zoo's manifest."
    )
    ap.add_argument("--select", nargs="*", metavar="NAME", help="validate the seeds of these (default: all) first")
    ap.add_argument("--workers", default="auto", help="evaluation processes for --select (default: auto)")
    ap.add_argument(
        "--results",
        action="append",
        default=[],
        metavar="NAME=FILE",
        help="with --select: an evaluate.py --json of NAME's seeds on its validation suite, not flown again",
    )
    ap.add_argument(
        "--leaderboard",
        type=Path,
        default=None,
        help="a leaderboard.json whose results the manifest carries (the repository's: docs/generated)",
    )
    args = ap.parse_args(argv)
    results = {}
    for item in args.results:
        name, sep, path = item.partition("=")
        if not sep or name not in CONFIGS or not Path(path).is_file():
            ap.error(f"--results {item!r}: expected NAME=FILE with NAME one of {', '.join(CONFIGS)} and FILE a file")
        results[name] = Path(path)
    try:
        chosen = None
        if args.select is not None:
            for name in args.select:
                if name not in CONFIGS:
                    ap.error(f"--select {name!r}: allowed {', '.join(CONFIGS)}")
            chosen = select(names=args.select or None, workers=args.workers, results=results)
        manifest = build_manifest(selection=chosen, leaderboard=args.leaderboard)
    except PolicyError as exc:
        print(f"fault_aircraft_env.agents.zoo: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # the manifest is written at the end, atomically: it was not touched
        print("fault_aircraft_env.agents.zoo: interrupted; the manifest was not written", file=sys.stderr)
        return 130
    atomic_write_json(MANIFEST, manifest)
    for name, entry in manifest["configs"].items():
        print(f"{name}: {len(entry['seeds'])} seeds, chosen {entry['default_seed']} on {entry['selected_on']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
