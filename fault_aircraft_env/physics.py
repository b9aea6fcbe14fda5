"""The physics version: what a flight's equations, aircraft data and failure models are.

``FaultAircraft-v0`` keeps its id (users know it); the physics changes under it are counted
here, recorded in the env's metadata, in every run's and every result's provenance, and listed
in the env's docstring (``FaultAircraftEnv``, "Version history"). Two scores compare only
when their physics version is the same.
"""

from __future__ import annotations

__all__ = ["PHYSICS_VERSION", "PHYSICS_VERSIONS", "physics_of"]

#: the package versions that changed the physics, oldest first (0.5 did not): see the env's
#: version history for what each changed
PHYSICS_VERSIONS = ("0.1", "0.2", "0.3", "0.4", "0.6")
#: the physics of this package
PHYSICS_VERSION = PHYSICS_VERSIONS[-1]


def physics_of(recorded: str | None, package_version: str | None) -> str | None:
    """The physics a run was trained on: as its ``config.json`` recorded it (0.6 onwards), else
    the last physics change at or before the package version it recorded; None if neither
    says."""
    if recorded:
        return recorded
    if not package_version:
        return None

    def key(v: str) -> tuple[int, ...]:
        return tuple(int(part) for part in v.split(".")[:2] if part.isdigit())

    known = [v for v in PHYSICS_VERSIONS if key(v) <= key(package_version)]
    return known[-1] if known else None
