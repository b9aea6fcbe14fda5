"""The physics version: what a flight's equations, aircraft data and failure models are.

``FaultAircraft-v0`` keeps its id (users know it); the physics changes under it are counted
here, recorded in the env's metadata, in every run's and every result's provenance, and listed
in the env's docstring (``FaultAircraftEnv``, "Version history"). Two scores compare only
when their physics version is the same.
"""

from __future__ import annotations

__all__ = ["PHYSICS_VERSION"]

#: the package version whose physics this is (0.1-0.4 changed it; 0.5 did not): see the env's
#: version history for what each changed
PHYSICS_VERSION = "0.6"
