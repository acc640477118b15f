"""Writing files so that a reader never sees half of one: write a temporary file in the same
folder, flush it to disk, then rename it over the target (``os.replace`` is atomic on POSIX).
A failure or a kill at any point leaves the old file (or none) and no temporary file behind,
except after ``kill -9``, which can leave a ``.NAME.<pid>.*.tmp``: the next write of the same file
removes it. A writer holds an ``flock`` on its temporary file until the rename, and a temporary file
is removed only when its process is gone and nobody holds that lock, so writers never remove each
other's work.
"""

from __future__ import annotations

import fcntl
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
    remove_stale_temps(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp")
    except OSError as e:
        raise DataFormatError(f"cannot write {path}: {e.strerror or e}") from None
    held = os.dup(fd)                           # the lock lives on this one until the rename
    try:
        fcntl.flock(held, fcntl.LOCK_EX)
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
    finally:
        os.close(held)


def remove_stale_temps(path: str | Path) -> list[Path]:
    """Remove the temporary files that killed writers of ``path`` left (``.NAME.<pid>.*.tmp`` whose
    process is gone and whose lock nobody holds); returns them."""
    path = Path(path)
    prefix = f".{path.name}."
    gone = []
    try:
        names = [n for n in os.listdir(path.parent or ".") if n.startswith(prefix) and n.endswith(".tmp")]
    except OSError:
        return gone
    for name in names:
        rest = name[len(prefix):-len(".tmp")].split(".")
        if len(rest) == 2 and rest[0].isdigit():          # .NAME.<pid>.<random>.tmp
            if _alive(int(rest[0])):
                continue
        elif len(rest) != 1:                              # another file's (.NAME.more.<pid>...)
            continue
        tmp = path.parent / name
        try:
            fd = os.open(tmp, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            tmp.unlink()
            gone.append(tmp)
        except OSError:
            pass
        finally:
            os.close(fd)
    return gone


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:                     # someone else's live process
        return True
    return True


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
