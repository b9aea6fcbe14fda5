"""Atomic result files: write to a temporary file beside the target, then rename.

An interrupted run leaves the previous file intact and no partial file behind: an
exception or Ctrl-C removes the temporary file at once; a run killed outright (SIGKILL)
cannot, so the next write of the same target removes temporary files whose writing
process no longer exists.
"""

from __future__ import annotations

import contextlib
import csv
import glob
import io
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

__all__ = [
    "atomic_open",
    "atomic_save",
    "atomic_write_files",
    "atomic_write_json",
    "atomic_write_text",
    "temp_name_ok",
]

# the process umask, read once (os.umask can only be read by setting it)
_UMASK = os.umask(0)
os.umask(_UMASK)
# how much of the target's name a temporary file carries: with the pid and mkstemp's suffix it
# stays far below a file system's 255 bytes, whatever legal name the target has
_NAME_PART = 64


def _prefix(path: Path) -> str:
    return f".{path.name[:_NAME_PART]}."


def temp_name_ok(path: str | Path) -> None:
    """Raise OSError now if a temporary file beside ``path`` cannot be made (a read-only or
    virtual folder such as /proc, a full disk): the check a long run makes before its work."""
    path = Path(path)
    folder = path.parent
    while not folder.exists():
        folder = folder.parent
    fd, tmp = tempfile.mkstemp(prefix=f"{_prefix(path)}{os.getpid()}.", suffix=".tmp", dir=folder)
    try:
        os.write(fd, b"x")
        os.fsync(fd)
    finally:
        os.close(fd)
        os.unlink(tmp)


@contextlib.contextmanager
def _staged(path: Path, mode: str) -> Iterator[tuple[IO[Any], str]]:
    """A temporary file beside ``path`` and its name: written in full and fsynced, readable as
    the umask allows (mkstemp makes 0600), and removed again if writing it fails."""
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_orphans(path)
    fd, tmp = tempfile.mkstemp(prefix=f"{_prefix(path)}{os.getpid()}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, encoding=None if "b" in mode else "utf-8") as fh:
            yield fh, tmp
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w") -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path``; on success it replaces ``path`` atomically."""
    path = Path(path)
    with _staged(path, mode) as (fh, tmp):
        yield fh
    try:
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _remove_orphans(path: Path) -> None:
    prefix = _prefix(path)
    for old in path.parent.glob(f"{glob.escape(prefix)}*.tmp"):
        try:
            pid = int(old.name[len(prefix) :].split(".", 1)[0])
        except ValueError:
            continue
        if pid == os.getpid():
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            with contextlib.suppress(FileNotFoundError):
                old.unlink()
        except PermissionError:  # alive, someone else's
            continue


def atomic_write_text(path: str | Path, text: str) -> None:
    with atomic_open(path) as fh:
        fh.write(text)


def atomic_write_json(path: str | Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def atomic_write_csv(path: str | Path, rows: list[dict[str, Any]]) -> None:
    """Rows of one set of keys (the first row's, in order) as a CSV file with a header."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def atomic_save(path: str | Path, save: Callable[[IO[bytes]], None]) -> None:
    """Atomically write binary content produced by ``save(fileobj)`` (e.g. ``fig.savefig``)."""
    with atomic_open(path, "wb") as fh:
        save(fh)


def atomic_write_files(texts: dict[str | Path, str | bytes]) -> None:
    """Write several files (text, or bytes) as a set: each is first written in full to a temporary file
    beside its target, and only when all of them are on disk are they renamed into place.
    If writing any fails, no target is touched (results.json and episodes.csv must agree)."""
    staged: list[tuple[str, Path]] = []
    try:
        for path, text in texts.items():
            path = Path(path)
            with _staged(path, "wb" if isinstance(text, bytes) else "w") as (fh, tmp):
                fh.write(text)
            staged.append((tmp, path))
    except BaseException:
        for tmp, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    for tmp, path in staged:
        os.replace(tmp, path)
