"""Ctrl-C and ``kill`` (SIGINT / SIGTERM) during a write: the write is undone, then the signal is
reported as :class:`Cancelled`.

A store write streams N-Quads into one Oxigraph transaction. A signal that arrives while the store
still reads the stream makes the next read raise, so the transaction is never committed; one that
arrives after the last read (while Oxigraph commits) is undone right after by deleting exactly the
nodes just written. Either way the KB is as it was. (``kill -9`` cannot be caught; the transaction
itself covers it: all or nothing.)
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Cancelled(KeyboardInterrupt):
    """A command or write stopped by SIGINT / SIGTERM; whatever it was writing was undone."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + int(self.signum)


class Window:
    """What :func:`deferred` saw: the signal that arrived, if any."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def check(self) -> None:
        """Raise :class:`Cancelled` if a signal arrived (called between pieces of a write)."""
        if self.signum is not None:
            raise Cancelled(self.signum)


@contextmanager
def deferred() -> Iterator[Window]:
    """Inside, SIGINT / SIGTERM only mark the window (``window.check()`` raises); the previous
    handlers come back on exit. Off the main thread signals cannot be handled, and nothing changes."""
    window = Window()
    if threading.current_thread() is not threading.main_thread():
        yield window
        return

    def mark(signum, frame) -> None:
        window.signum = signum

    old = {s: signal.signal(s, mark) for s in SIGNALS}
    try:
        yield window
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextmanager
def cancellable() -> Iterator[None]:
    """For a whole command: SIGTERM (and SIGINT) raise :class:`Cancelled` instead of killing the
    process, so the command can undo what it did and say so."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame) -> None:
        raise Cancelled(signum)

    old = {s: signal.signal(s, stop) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
