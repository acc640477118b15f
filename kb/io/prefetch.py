"""The N-Quads helper thread of the import: the next observations' N-Quads are made while the store
loads the last ones (used by :mod:`linkkb.io.ingest`)."""

from __future__ import annotations

from typing import Iterable, Iterator

_DONE = object()


def prefetched(pieces: Iterable[str], chunk: int = 1000, depth: int = 8) -> Iterator[str]:
    """``pieces``, made by a helper thread up to ``depth`` chunks of ``chunk`` pieces ahead.

    The store (Oxigraph's ``load``) parses and inserts with the GIL released, and calls back into
    Python only to read; so the N-Quads of the next observations are made while the store works on
    the last ones. An exception in the helper (a bad row) is raised here, in the reader, where it
    aborts the store's transaction as before; when the reader stops early (the store failed, Ctrl-C)
    the helper stops too. Order and content are exactly those of ``pieces``."""
    import itertools
    import queue
    import threading

    q: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def put(item: object) -> None:
        while not stop.is_set():
            try:
                q.put(item, timeout=0.1)
                return
            except queue.Full:
                pass

    def produce() -> None:
        try:
            it = iter(pieces)
            while not stop.is_set():
                block = list(itertools.islice(it, chunk))
                if not block:
                    break
                put(block)
            put(_DONE)
        except BaseException as e:      # handed to the reader, raised there
            put(e)

    helper = threading.Thread(target=produce, name="linkkb-import-nquads", daemon=True)
    helper.start()
    try:
        while True:
            item = q.get()
            if item is _DONE:
                return
            if isinstance(item, BaseException):
                raise item
            yield from item
    finally:
        stop.set()
        helper.join()
