"""A KB folder owned by a running server (``linkkb serve --kb DIR``), and how others use it meanwhile.

One process owns an on-disk store: RocksDB opens a folder for writing in one process only, and
pyoxigraph documents a read-only handle opened while another process writes as undefined behaviour
(a read-only instance reads the files the writer compacts away and sees none of its later writes).
So while the server runs, it is the store's only user, and every other process reaches the facts
through the server's SPARQL endpoint:

- The server writes ``DIR/serve.json`` (``url``, ``pid``, ``token``; mode 0600, so only the folder's
  owner can read the token, as with any token file kept beside the data) once it listens, and removes
  it when it stops. A record whose server is gone (``kill -9``) is recognised by the folder's lock:
  a live server holds it alone, so if a shared lock can be taken the record is stale and ignored.
- A **reader** of such a folder (``stats``, ``sparql``, ``ask``, ``find``, ``export``, ``evaluate``,
  ``train``) opens the KB beside the server: ``kb.json`` and ``models/`` from the folder (both are
  replaced by renames, so a reader never sees half of one), the facts through a :class:`SparqlStore`
  on the server's ``/sparql`` with its token. It sees the server's writes as they commit and never
  takes the folder's lock, so it neither waits for the server nor blocks it.
- A **writer** (``import``, ``infer``, ``sparql --update``, a second ``serve``) gets one error naming
  the server and the endpoints that write through it.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
from pathlib import Path
from typing import Any

from linkkb.ontology import LinkKBError

OWNER_FILE = "serve.json"


class ServedElsewhere(LinkKBError):
    """A write to a KB folder that a running server owns."""


def write_owner(folder: Path, url: str, token: str | None) -> Path:
    """Record that this process serves ``folder`` at ``url`` (temp file + rename, mode 0600)."""
    path = folder / OWNER_FILE
    temp = folder / f".{OWNER_FILE}.{os.getpid()}"
    fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        json.dump({"url": url.rstrip("/"), "pid": os.getpid(), "token": token or None}, f)
    os.replace(temp, path)
    return path


def clear_owner(folder: Path) -> None:
    """Remove this process's record (a record another process wrote is left alone)."""
    owner = _read(folder)
    if owner is not None and owner.get("pid") == os.getpid():
        try:
            (folder / OWNER_FILE).unlink()
        except FileNotFoundError:
            pass


def live_owner(folder: Path) -> dict | None:
    """The record of the server that owns ``folder`` now (``url``, ``pid``, ``token``), or None."""
    owner = _read(folder)
    if owner is None or owner.get("pid") == os.getpid() or not _held_alone(folder):
        return None
    return owner


def owner_for(folder: Path | None, read_only: bool) -> dict | None:
    """The live owner of ``folder`` for a reader (None: none, open the folder as usual); a writer
    gets :class:`ServedElsewhere` when there is one."""
    owner = live_owner(folder) if folder is not None else None
    if owner is not None and not read_only:
        raise refuse_write(folder, owner)
    return owner


def _read(folder: Path) -> dict | None:
    try:
        owner = json.loads((folder / OWNER_FILE).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(owner, dict) or not isinstance(owner.get("url"), str):
        return None
    return owner


def _held_alone(folder: Path) -> bool:
    """Whether some process holds the folder's lock alone (a writer: the server whose record it is)."""
    from linkkb.store.folder import LOCK_FILE

    try:
        fd = os.open(folder / LOCK_FILE, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError as e:
        return e.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK)
    finally:
        os.close(fd)                # closing drops a lock taken just now
    return False


def served_store(owner: dict) -> Any:
    """A store reaching the facts through the owning server's SPARQL endpoint."""
    from linkkb.store.remote import SparqlStore

    url = owner["url"] + "/sparql"
    return SparqlStore(endpoint=url, update=url, token=owner.get("token") or None)


def refuse_write(folder: Path, owner: dict) -> ServedElsewhere:
    """The error for a write to a folder ``owner`` serves."""
    return ServedElsewhere(
        f"the KB at {folder} is served by linkkb serve (pid {owner.get('pid')}) at {owner['url']}, which owns "
        "its store; write through it (POST /observations, POST /train, POST /sparql updates when it runs with "
        "--allow-updates) or stop it first")
