"""Atomic file writes: write to a temporary file beside the target, fsync, then rename over it.

A reader (or a crash) never sees a half-written file: either the old content or the new one. The temporary file
is `.NAME.XXXXXXXX.tmp` in the target's folder (a run folder being assembled is `.NAME.XXXXXXXX.tmp` too), so a
killed write leaves only names that match `.*.tmp`. A `Write` puts a file's bytes into an open binary handle.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import numpy as np

from ristool.errors import RistoolError

Write = Callable[[IO[bytes]], Any]


def _umask() -> int:
    """The process's umask. On Linux it is read from /proc/self/status, leaving it alone; elsewhere it is set
    and restored, which is not safe while another thread creates files."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0)
    os.umask(mask)
    return mask


def staging_dir(path: str | Path) -> Path:
    """A new empty folder `.NAME.XXXXXXXX.tmp` beside `path`, with the mode a plain mkdir would give it, to be
    filled and then renamed to `path` (`os.replace`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    os.chmod(staging, 0o777 & ~_umask())
    return staging


def atomic_write(path: str | Path, write: Write) -> Path:
    """Call `write(f)` on a binary temporary file in `path`'s folder and rename it to `path` when it succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would hide results from the rest of a group on a cluster
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def text_writer(text: str) -> Write:
    return lambda f: f.write(text.encode("utf-8"))


def npz_writer(arrays: dict[str, np.ndarray]) -> Write:
    """`np.savez` of `arrays` (never pickles: object arrays are refused by the readers)."""
    return lambda f: np.savez(f, **arrays)  # type: ignore[arg-type]


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write(path, text_writer(text))


def check_writable_dir(path: str | Path, key: str) -> Path:
    """Refuse, before any work, a folder that cannot be written: `path` (or, where it does not exist yet, the
    nearest folder above it that does) is tried with a temporary folder made and removed in it. A path that is
    a file, or a folder this process may not write, is a `RistoolError` naming `key`; nothing is left behind."""
    path = Path(path)
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        what = "is a file" if existing == path else f"lies under {existing}, which is a file"
        raise RistoolError(f"{key}={path}: {what}; expected a folder ristool can write into")
    try:
        Path(tempfile.mkdtemp(prefix=".ristool-probe.", suffix=".tmp", dir=existing)).rmdir()
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise RistoolError(
            f"{key}={path}: cannot be written ({reason}); expected a folder ristool can write into"
        ) from None
    return path
