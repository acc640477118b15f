"""The KB folder as a robot's working memory: who may open it, and the models kept in it.

```
DIR/kb.json             schema, store kind, name, data version (written to a temp file and renamed)
DIR/kb.lock             the lock: readers share it, one writer holds it alone
DIR/oxigraph/           the RDF store
DIR/models/<reasoner>/  weights.safetensors + config.json + trained_on.json (the data it was fit on)
```

**Locking.** Readers (``stats``, ``sparql``, ``ask``, ``export``, ``train``) take a shared lock and open
the store read-only, so any number of them run side by side. A writer (``import``) takes the lock
alone; while readers or another writer hold it, it says so once and waits (``timeout`` seconds,
then a clear error) instead of failing at once. The locks are ``flock`` locks: the kernel drops
them when a process dies, even by ``kill -9``, so a crash never leaves a stale lock.

**Data version.** ``kb.json`` holds a random ``data_version`` that every change of the observed facts
replaces (before the store is written, so a crash can only make a model look stale, never fresh).
A stored model records the version it was trained on; ``ask`` compares the two.

**Models** are written to a fresh folder under ``models/`` and swapped in by renames, so a reader
sees the old model or the new one, never half of one. Writers of models (``train`` runs, which hold
the folder's lock only shared) take an ``flock`` of ``models/`` alone for the swap and for clearing
what a killed writer left, so two trains at once end one after the other (the last one wins) and
neither removes the other's model in progress; each writes its model to its own
``.new-<name>-<uuid>`` folder and holds that folder's ``flock`` while it does, so a cleanup removes
only the folders of dead writers.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
import stat
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from linkkb.ontology import DataFormatError, ModelError, write_text
from linkkb.ontology.errors import LinkKBError

META_FILE = "kb.json"
LOCK_FILE = "kb.lock"
MODELS_DIR = "models"
TRAINED_ON = "trained_on.json"
DEFAULT_LOCK_TIMEOUT = 30.0


_COMMAND: list[str] = []


def set_command(text: str) -> None:
    """Name the command this process runs (``linkkb serve``): a writer records it in the lock file,
    so those who wait are told who holds the folder."""
    _COMMAND[:] = [text]


def this_command() -> str:
    """The command set with :func:`set_command`, else this program's name (``python robot.py``)."""
    if _COMMAND:
        return _COMMAND[0]
    script = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else ""
    return " ".join(x for x in (Path(sys.executable).name, script) if x) or "python"


def read_meta(folder: Path) -> dict | None:
    """The folder's ``kb.json`` (schema, store, name, data version), or None when it has none."""
    path = folder / META_FILE
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise DataFormatError(f"{path} is corrupt: {e}") from None


def meta_of(name: str, store: Any, data_version: str, schema: Any) -> dict:
    """The content of ``kb.json``; a remote store's URLs go with it, never its credentials."""
    meta = {"format": 1, "name": name, "store": store.kind, "data_version": data_version,
            "schema": schema.to_dict()}
    if hasattr(store, "options"):
        meta["store_options"] = store.options()
    return meta


def write_meta(folder: Path, name: str, store: Any, data_version: str, schema: Any) -> None:
    """Write ``kb.json`` (temp file + rename)."""
    write_text(folder / META_FILE, json.dumps(meta_of(name, store, data_version, schema), indent=1))


def lock_folder(folder: Path, read_only: bool, timeout: float, report: Callable[[str], None] | None) -> "FolderLock":
    """Check that ``folder`` can hold a KB (and holds one when reading), create it, and take its lock:
    shared for a reader, alone for a writer (which tells ``report`` once while it waits)."""
    if folder.exists() and not folder.is_dir():
        raise DataFormatError(f"{folder} is a file, not a KB folder")
    if read_only and not (folder / META_FILE).exists():
        raise DataFormatError(f"no knowledge base at {folder}; create one with 'linkkb import FILE --kb {folder}'")
    folder.mkdir(parents=True, exist_ok=True)
    return FolderLock(folder, exclusive=not read_only, timeout=timeout, report=report).acquire()


class LockTimeout(LinkKBError, TimeoutError):
    """The KB folder stayed in use longer than the lock timeout."""


class FolderLock:
    """A shared (reader) or exclusive (writer) ``flock`` on ``DIR/kb.lock``."""

    def __init__(self, folder: Path, exclusive: bool, timeout: float = DEFAULT_LOCK_TIMEOUT,
                 report: Callable[[str], None] | None = None, what: str = "") -> None:
        self.folder, self.exclusive, self.timeout = folder, exclusive, timeout
        self.report, self.what = report, what
        self._fd: int | None = None

    def acquire(self) -> "FolderLock":
        path = self.folder / LOCK_FILE
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        mode = fcntl.LOCK_EX if self.exclusive else fcntl.LOCK_SH
        deadline = time.monotonic() + self.timeout
        told = False
        while True:
            try:
                fcntl.flock(fd, mode | fcntl.LOCK_NB)
                break
            except OSError as e:
                if e.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    os.close(fd)
                    raise
            holder = _holder(fd)
            if time.monotonic() >= deadline:
                os.close(fd)
                raise LockTimeout(f"the KB at {self.folder} is still in use ({holder}) after "
                                  f"{self.timeout:g} s; try again when it is done (--lock-timeout SECONDS)")
            if not told:
                told = True
                if self.report is not None:
                    self.report(f"waiting for the KB at {self.folder}: in use ({holder}); "
                                f"waiting up to {self.timeout:g} s ...")
            time.sleep(0.05)
        if self.exclusive:          # say who holds it, for the messages of those who wait
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"written by pid {os.getpid()}: {self.what or this_command()}".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        if self.exclusive:
            os.ftruncate(self._fd, 0)
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None


def _holder(fd: int) -> str:
    """Who holds the lock: the writer's record in the lock file, else the readers' pids and commands
    (from the kernel's lock table, ``/proc/locks``, where there is one)."""
    try:
        text = os.pread(fd, 200, 0).decode(errors="replace").strip()
    except OSError:
        text = ""
    if text:
        return text
    readers = [p for p in _flock_holders(fd) if p != os.getpid()]
    if len(readers) == 1:
        return f"read by pid {readers[0]}: {_command_of(readers[0])}"
    if readers:
        shown = ", ".join(f"pid {p}: {_command_of(p)}" for p in readers[:3])
        return f"read by {len(readers)} processes: {shown}{', ...' if len(readers) > 3 else ''}"
    return "read by another process"


def _flock_holders(fd: int) -> list[int]:
    """Pids holding an ``flock`` on the file of ``fd`` (waiters not counted); [] where unknown."""
    try:
        st = os.fstat(fd)
        with open("/proc/locks") as f:
            table = f.read().splitlines()
    except OSError:
        return []
    where = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    pids = []
    for line in table:
        parts = line.split()
        if len(parts) >= 6 and parts[1] == "FLOCK" and parts[5] == where and parts[4].isdigit():
            pids.append(int(parts[4]))
    return sorted(set(pids))


def _command_of(pid: int) -> str:
    """A short name of a process's command: ``linkkb train`` for linkkb, else its program and script."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            argv = [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
    except OSError:
        return "unknown command"
    for i, a in enumerate(argv):
        if Path(a).name == "linkkb" or (a in ("linkkb", "linkkb.app.cli") and i and argv[i - 1] == "-m"):
            return " ".join(["linkkb"] + argv[i + 1:i + 2])
    return " ".join(Path(a).name if j == 0 else a for j, a in enumerate(argv[:2])) or "unknown command"


# ---- the folder of a remote store ------------------------------------------------------------------
def data_home() -> Path:
    """linkkb's own data folder: ``$LINKKB_HOME``, else ``$XDG_DATA_HOME/linkkb``, else
    ``~/.local/share/linkkb``."""
    if os.environ.get("LINKKB_HOME"):
        return Path(os.environ["LINKKB_HOME"])
    xdg = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(xdg) / "linkkb"


def remote_folder(endpoint: str) -> Path:
    """The KB folder that a remote store used without ``--kb DIR`` gets: ``kb.json`` (schema, URLs,
    data version) and ``models/`` under :func:`data_home` ``/remote/<host_port_path>-<hash>/``, one
    per query URL, so ``train`` and a later ``ask`` or ``infer`` on the same endpoint meet."""
    import hashlib
    import re

    slug = re.sub(r"[^A-Za-z0-9.-]+", "_", endpoint.split("://", 1)[-1]).strip("_")[:80] or "endpoint"
    return data_home() / "remote" / f"{slug}-{hashlib.sha256(endpoint.encode()).hexdigest()[:10]}"


# ---- models in the folder ------------------------------------------------------------------------
@dataclass(frozen=True)
class StoredModel:
    """A model folder in ``DIR/models/`` and what it was trained on."""

    path: Path
    reasoner: str
    data_version: str
    observations: int
    trained_at: str
    info: dict


def model_dir(folder: Path, reasoner: str) -> Path:
    return folder / MODELS_DIR / _safe(reasoner)


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "_"


def save_model(folder: Path, model: Any, trained_on: dict) -> Path:
    """Save ``model`` as ``DIR/models/<name>/`` atomically (see :func:`save_model_at`); model writers
    of one folder take turns at the swap, and each clears what killed ones left."""
    return save_model_at(model_dir(folder, model.name), model, trained_on)


def save_model_at(target: Path, model: Any, trained_on: dict) -> Path:
    """Save ``model`` as the folder ``target``, atomically: written to a fresh sibling folder (unique
    to this writer, which holds an ``flock`` on it while it writes), then swapped in by two renames
    (the old folder is removed after) while this writer holds the parent folder's ``flock`` alone.
    No lock files: the locks are on the folders themselves. Returns the folder."""
    target = Path(target)
    if _is_non_folder(target):
        raise ModelError(f"cannot save a model as {target}: it is a file")
    target.parent.mkdir(parents=True, exist_ok=True)
    fresh = target.with_name(f".new-{target.name}-{uuid.uuid4().hex}")
    with _locked(target.parent):            # made and claimed under the lock: no cleanup can take it
        fresh.mkdir()
        claim = _lock_fd(fresh, fcntl.LOCK_EX)
    try:
        model.save(fresh)                   # outside the parent's lock: writers write side by side
        write_text(fresh / TRAINED_ON, json.dumps(trained_on, indent=1))
        with _locked(target.parent):
            _clear_leftovers(target.parent, keep=fresh)
            _swap_in(fresh, target)
    finally:
        shutil.rmtree(fresh, ignore_errors=True)
        os.close(claim)
    return target


def _is_non_folder(path: Path) -> bool:
    """Whether something other than a folder is at ``path``: one ``stat``, so a folder that another
    writer is swapping (gone for an instant) never reads as a file."""
    try:
        return not stat.S_ISDIR(os.stat(path).st_mode)
    except FileNotFoundError:
        return False


def _swap_in(fresh: Path, target: Path) -> None:
    """Rename ``fresh`` to ``target``; an existing ``target`` moves aside first and is removed after
    (put back if the second rename fails)."""
    old = target.with_name(f".old-{target.name}-{uuid.uuid4().hex}")
    if target.exists():
        os.replace(target, old)
    try:
        os.replace(fresh, target)
    except BaseException:
        if old.exists() and not target.exists():
            os.replace(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _lock_fd(folder: Path, mode: int) -> int:
    """An open descriptor of ``folder`` holding ``flock`` ``mode`` (raises OSError if NB and taken)."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, mode)
    except BaseException:
        os.close(fd)
        raise
    return fd


class _locked:
    """The ``flock`` of a folder held alone (the kernel drops it if the process dies)."""

    def __init__(self, folder: Path) -> None:
        self.folder, self._fd = folder, -1

    def __enter__(self) -> "_locked":
        self._fd = _lock_fd(self.folder, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc) -> None:
        os.close(self._fd)


def recover(folder: Path) -> None:
    """Finish what a killed :func:`save_model` left (holding ``models/``'s lock): put back an
    ``.old-`` folder whose model is missing, and remove superseded ``.old-`` folders and the
    ``.new-`` folders of writers that are gone."""
    models = folder / MODELS_DIR
    if not models.is_dir():
        return
    with _locked(models):
        _clear_leftovers(models)


def _clear_leftovers(models: Path, keep: Path | None = None) -> None:
    """What killed writers left in ``models`` (the caller holds its lock): ``.old-`` folders, and
    ``.new-`` folders whose writer is gone (nobody holds the folder's own lock)."""
    for p in sorted(models.glob(".old-*")):
        name = p.name[len(".old-"):].rsplit("-", 1)[0]
        if not (models / name).exists():
            try:
                os.replace(p, models / name)
                continue
            except OSError:
                pass
        shutil.rmtree(p, ignore_errors=True)
    for p in models.glob(".new-*"):
        if p == keep:
            continue
        try:
            fd = _lock_fd(p, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:                     # a live writer's (or gone already)
            continue
        try:
            shutil.rmtree(p, ignore_errors=True)
        finally:
            os.close(fd)


def stored_model(folder: Path, reasoner: str) -> StoredModel | None:
    """The stored model of ``reasoner``, or None when the folder has none."""
    path = model_dir(folder, reasoner)
    if not (path / TRAINED_ON).exists():
        if path.exists():
            raise ModelError(f"{path} is not a complete model folder (no {TRAINED_ON}); "
                             f"train it again with 'linkkb train --kb {folder} --reasoner {reasoner}'")
        return None
    _check_holds(path, reasoner, folder)
    try:
        meta = json.loads((path / TRAINED_ON).read_text())
        return StoredModel(path, reasoner, str(meta["data_version"]), int(meta["observations"]),
                           str(meta.get("trained_at", "")), dict(meta.get("info", {})))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ModelError(f"{path / TRAINED_ON} is corrupt: {e}") from None


def _check_holds(path: Path, reasoner: str, folder: Path) -> None:
    """Refuse a model folder whose stored reasoner is not ``reasoner`` (a folder copied or renamed
    by hand would otherwise answer, and be recorded in provenance, under the wrong name)."""
    from linkkb.reasoners.base import read_model_config

    held = read_model_config(path)["reasoner"]
    if held != reasoner:
        raise ModelError(f"{path} holds a {held!r} model, not {reasoner!r}; ask with --reasoner {held}, "
                         f"or train it again: linkkb train --kb {folder} --reasoner {reasoner}")


def stored_models(folder: Path) -> list[str]:
    """Names of the reasoners with a model in the folder."""
    models = folder / MODELS_DIR
    if not models.is_dir():
        return []
    return sorted(p.name for p in models.iterdir() if not p.name.startswith(".") and (p / TRAINED_ON).exists())
