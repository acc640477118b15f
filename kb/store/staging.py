"""A big write to a KB folder as one swap: load a copy of the store, then commit by a journal.

```
DIR/oxigraph/                 the store everyone reads
DIR/.staging-<id>/            the copy an import loads (a hard-linked backup of oxigraph/, then bulk_load)
DIR/commit.json               the journal: which staging folder replaces oxigraph/, and the new kb.json
DIR/.old-<id>/                the replaced store, removed once the swap is done
```

Oxigraph's bulk loader is fast and holds little memory, but it is not transactional: a failure half-way
leaves half. So it never writes the store that readers use. :meth:`Staging.open` makes a copy of the
store (``Store.backup``: hard links to its immutable files, cheap however big the store is); the import
bulk-loads into the copy; :meth:`Staging.commit` writes the journal (the commit point: one rename)
and swaps the folders, then writes ``kb.json`` from the journal.

**After kill -9.** Every open of the folder, reader or writer, first calls :func:`recover` under its own
lock: a journal means the write was committed, so the swap is finished (idempotent steps); staging
folders without a journal are abandoned imports and are removed; so are ``.old-`` folders. Both are
renames and deletions, not a replay of data: an open after a kill costs about what a healthy one does,
and the folder is exactly as before the write or exactly as after it.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import uuid
from pathlib import Path
from typing import Any

from linkkb.ontology import DataFormatError, write_text

JOURNAL = "commit.json"
STAGING_PREFIX = ".staging-"
OLD_PREFIX = ".old-"
RECOVERY_LOCK = "recovery.lock"
#: What a killed write can leave in the folder: copies, replaced stores, temp files of kb.json and the journal.
LEFTOVERS = (STAGING_PREFIX, OLD_PREFIX, ".kb.json.", f".{JOURNAL}.")


class Staging:
    """One staged write into the store folder ``DIR/<store_dir>`` of a KB folder."""

    def __init__(self, folder: Path, store_dir: str) -> None:
        self.folder, self.store_dir = Path(folder), store_dir
        self.id = uuid.uuid4().hex[:12]
        self.path = self.folder / f"{STAGING_PREFIX}{self.id}"

    def open(self, live) -> Any:
        """The staging store: a copy of ``live`` (an on-disk :class:`linkkb.store.oxigraph_store.OxigraphStore`),
        open for writing."""
        from linkkb.store.oxigraph_store import OxigraphStore

        live.flush()
        live.backup(self.path)
        return OxigraphStore(self.path)

    def commit(self, staged, live, meta: dict) -> None:
        """Make the staged store the KB's store and ``meta`` its kb.json, all or nothing: closes
        ``staged``, writes the journal, swaps the folders, reopens ``live`` on the new store."""
        staged.close()
        self.write_journal(meta)
        live.close()                # before the rename: RocksDB writes to the path it was opened at
        finish(self.folder)
        live.reopen()

    def write_journal(self, meta: dict) -> None:
        """The commit point: from now on every open finishes the swap (one atomic rename)."""
        write_text(self.folder / JOURNAL, json.dumps({"staging": self.path.name, "store": self.store_dir,
                                                      "old": f"{OLD_PREFIX}{self.id}", "meta": meta}))

    def abort(self, staged=None) -> None:
        """Drop the staged copy (nothing of it was ever visible)."""
        if staged is not None:
            staged.close()
        shutil.rmtree(self.path, ignore_errors=True)


def finish(folder: Path) -> bool:
    """Complete a committed swap from its journal (each step can be repeated after a kill);
    returns whether there was one."""
    journal = folder / JOURNAL
    if not journal.exists():
        return False
    try:
        j = json.loads(journal.read_text())
        staging, store, old, meta = folder / j["staging"], folder / j["store"], folder / j["old"], j["meta"]
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise DataFormatError(f"{journal} is corrupt ({e}); the KB folder needs repair by hand") from None
    if staging.exists():
        if store.exists():
            os.replace(store, old)
        os.replace(staging, store)
    write_text(folder / "kb.json", json.dumps(meta, indent=1))
    journal.unlink()
    shutil.rmtree(old, ignore_errors=True)
    return True


def recover(folder: Path) -> None:
    """Finish a committed swap and remove what abandoned ones left (see the module doc). Call it
    while holding the folder's lock (shared or exclusive), so no live writer is staging: any
    staging folder found then is an orphan."""
    folder = Path(folder)
    if not folder.is_dir() or not any(p.name == JOURNAL or p.name.startswith(LEFTOVERS) for p in folder.iterdir()):
        return
    fd = os.open(folder / RECOVERY_LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)          # two readers opening at once: one recovers
        finish(folder)
        for p in folder.iterdir():
            if p.name.startswith((STAGING_PREFIX, OLD_PREFIX)):
                shutil.rmtree(p, ignore_errors=True)
            elif p.name.startswith(LEFTOVERS):      # a temp file of kb.json or the journal, never renamed
                p.unlink(missing_ok=True)
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
