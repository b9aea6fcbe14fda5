"""Where a result came from: the git commit of the code that produced it.

Recorded in every run's ``config.json`` and every evaluation's ``results.json``, so that a
figure can be traced to the code, beside the package version (which names the physics).
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

__all__ = ["git_commit"]

_ROOT = Path(__file__).resolve().parents[1]


@functools.cache
def git_commit() -> str | None:
    """``HEAD``'s hash, with ``-dirty`` when tracked files differ from it; None outside a git
    checkout (an installed wheel) or without git."""
    try:
        head = subprocess.run(
            ["git", "-C", str(_ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(_ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{head}-dirty" if dirty else head
