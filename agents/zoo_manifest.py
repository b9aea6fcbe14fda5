"""Where the model zoo's files are, its manifest, and ``zoo:NAME`` resolved to a model file
checked against the manifest's sha256 (``agents/zoo.py`` builds the manifest). A leaf module:
the loaders resolve ``zoo:`` specs with it."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from .errors import ConfigError

__all__ = ["MANIFEST", "ZOO", "ZOO_ENV", "load_manifest", "resolve", "zoo_folder"]

ROOT = Path(__file__).resolve().parents[1]  # the repository, in a checkout
ZOO = Path(__file__).resolve().parent / "zoo"  # in a checkout the repository's agents/zoo; in a wheel, its manifest
MANIFEST = ZOO / "manifest.json"
ZOO_ENV = "FAE_ZOO"  # a folder holding the zoo's files (a checkout's agents/zoo), for an installed package
WHERE = (
    "the zoo's models are in the repository (agents/zoo of a clone), not in the wheel: clone it and set "
    f"{ZOO_ENV}=CLONE/agents/zoo, or pass zoo=FOLDER"
)
SCHEMA = 1
PREFIX = "zoo:"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def zoo_folder(zoo: str | Path | None = None) -> Path:
    """Where the zoo's files are read from: ``zoo``, else ``$FAE_ZOO``, else the package's own."""
    if zoo is not None:
        return Path(zoo)
    return Path(os.environ[ZOO_ENV]) if os.environ.get(ZOO_ENV) else ZOO


def load_manifest(zoo: Path = ZOO) -> dict[str, Any]:
    """The folder's manifest, else the one the package ships (checked against the folder's files
    when a model is resolved)."""
    path = zoo / "manifest.json"
    if not path.is_file():
        path = MANIFEST
    if not path.is_file():
        raise ConfigError(f"no zoo manifest at {str(zoo / 'manifest.json')!r}: {WHERE}")
    doc = json.loads(path.read_text(encoding="utf-8"))
    if doc.get("schema") != SCHEMA:
        raise ConfigError(f"zoo manifest {str(path)!r}: schema {doc.get('schema')!r}; this code reads {SCHEMA}")
    return doc


def resolve(spec: str, zoo: str | Path | None = None) -> Path:
    """The model file of ``zoo:NAME`` (the configuration's chosen seed) or ``zoo:NAME/sK``, from
    :func:`zoo_folder`, after checking its sha256 against the manifest."""
    zoo = zoo_folder(zoo)
    name = spec[len(PREFIX) :] if spec.startswith(PREFIX) else spec
    name, _, seed = name.partition("/")
    configs = load_manifest(zoo)["configs"]
    if name not in configs:
        raise ConfigError(f"zoo:{name}: no such configuration; available: {', '.join(sorted(configs))}")
    entry = configs[name]
    seed = seed or entry["default_seed"]
    if seed not in entry["seeds"]:
        raise ConfigError(f"zoo:{name}/{seed}: no such seed; available: {', '.join(entry['seeds'])}")
    path = zoo / name / seed / "model.zip"
    if not path.parent.is_dir():
        raise ConfigError(f"zoo:{name}/{seed}: no folder {str(path.parent)!r}; {WHERE}")
    for fname, digest in entry["seeds"][seed]["files"].items():
        f = zoo / name / seed / fname
        if not f.is_file() or _sha256(f) != digest:
            raise ConfigError(f"zoo:{name}/{seed}: {str(f)!r} is missing or differs from the manifest's sha256")
    return path
