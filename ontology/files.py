"""Writing files so that a reader never sees half of one: write a temporary file in the same
folder, flush it to disk, then rename it over the target (``os.replace`` is atomic on POSIX).
A failure or a kill at any point leaves the old file (or none) and no temporary file behind,
except after ``kill -9``, which can leave a ``.NAME.*.tmp`` that the next write does not mind.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

from .errors import DataFormatError


@contextmanager
def atomic_write(path: str | Path, binary: bool = False) -> Iterator[IO]:
    """``with atomic_write(p) as f: f.write(...)``: ``p`` appears complete or not at all."""
    path = Path(path)
    if path.is_dir():
        raise DataFormatError(f"cannot write {path}: it is a directory")
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise DataFormatError(f"cannot write {path}: {e.strerror or e}") from None
    try:
        os.fchmod(fd, _mode(path))              # mkstemp makes 0600; give what open() would
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8"})) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _mode(path: Path) -> int:
    try:
        return path.stat().st_mode & 0o777      # keep an existing file's mode
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def write_text(path: str | Path, text: str) -> Path:
    """Write a whole text file atomically; returns the path."""
    with atomic_write(path) as f:
        f.write(text)
    return Path(path)
