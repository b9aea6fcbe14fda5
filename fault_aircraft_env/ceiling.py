"""The ceiling of each shipped suite: what the privileged ``planner`` scores on it.

``data/ceiling/SUITE.json`` holds the planner's and ``none``'s results on one version of a
suite (written by ``python scripts/ceiling.py --suite SUITE``, with the command and commit
that made them). A score then reads on the suite's normalized scale, as D4RL puts its
expert at 100: ``none`` at 0 and ``planner`` at 100.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

__all__ = ["ceiling", "normalized"]


def ceiling(suite: str, version: int) -> dict[str, Any] | None:
    """The stored ceiling of ``suite`` at ``version``, or None if there is none for it (another
    version, a file, a held-out draw)."""
    ref = resources.files("fault_aircraft_env") / "data" / "ceiling" / f"{suite}.json"
    if not ref.is_file():
        return None
    doc = json.loads(ref.read_text(encoding="utf-8"))
    return doc if doc.get("suite") == suite and doc.get("suite_version") == version else None


def normalized(score: float, doc: dict[str, Any]) -> float:
    """``score`` on the ceiling's scale: 0 for ``none``'s mean score, 100 for the planner's."""
    floor, top = doc["none"]["score"], doc["planner"]["score"]
    return 100.0 * (score - floor) / (top - floor)
