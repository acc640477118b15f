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
sees the old model or the new one, never half of one.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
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
    return FolderLock(folder, exclusive=not read_only, timeout=timeout, report=report,
                      what="a write (import)").acquire()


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
            os.pwrite(fd, f"written by pid {os.getpid()}{': ' + self.what if self.what else ''}".encode(), 0)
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
    try:
        text = os.pread(fd, 200, 0).decode(errors="replace").strip()
    except OSError:
        text = ""
    return text or "read by another process"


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
    """Save ``model`` as ``DIR/models/<name>/`` atomically (see :func:`save_model_at`)."""
    recover(folder)
    return save_model_at(model_dir(folder, model.name), model, trained_on)


def save_model_at(target: Path, model: Any, trained_on: dict) -> Path:
    """Save ``model`` as the folder ``target``, atomically: written to a fresh sibling folder, then
    swapped in by two renames (the old folder is removed after). Returns the folder."""
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise ModelError(f"cannot save a model as {target}: it is a file")
    target.parent.mkdir(parents=True, exist_ok=True)
    fresh = target.with_name(f".new-{target.name}-{uuid.uuid4().hex[:8]}")
    old = target.with_name(f".old-{target.name}-{uuid.uuid4().hex[:8]}")
    try:
        model.save(fresh)
        write_text(fresh / TRAINED_ON, json.dumps(trained_on, indent=1))
        if target.exists():
            os.replace(target, old)
        os.replace(fresh, target)
    except BaseException:
        if old.exists() and not target.exists():
            os.replace(old, target)
        shutil.rmtree(fresh, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)
    return target


def recover(folder: Path) -> None:
    """Finish what a killed :func:`save_model` left: put back an ``.old-`` folder whose model is
    missing, and remove unfinished ``.new-`` folders and superseded ``.old-`` ones."""
    models = folder / MODELS_DIR
    if not models.is_dir():
        return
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
        shutil.rmtree(p, ignore_errors=True)


def stored_model(folder: Path, reasoner: str) -> StoredModel | None:
    """The stored model of ``reasoner``, or None when the folder has none."""
    path = model_dir(folder, reasoner)
    if not (path / TRAINED_ON).exists():
        if path.exists():
            raise ModelError(f"{path} is not a complete model folder (no {TRAINED_ON}); "
                             f"train it again with 'linkkb train --kb {folder} --reasoner {reasoner}'")
        return None
    try:
        meta = json.loads((path / TRAINED_ON).read_text())
        return StoredModel(path, reasoner, str(meta["data_version"]), int(meta["observations"]),
                           str(meta.get("trained_at", "")), dict(meta.get("info", {})))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ModelError(f"{path / TRAINED_ON} is corrupt: {e}") from None


def stored_models(folder: Path) -> list[str]:
    """Names of the reasoners with a model in the folder."""
    models = folder / MODELS_DIR
    if not models.is_dir():
        return []
    return sorted(p.name for p in models.iterdir() if not p.name.startswith(".") and (p / TRAINED_ON).exists())
