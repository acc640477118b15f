"""Ctrl-C and ``kill`` (SIGINT / SIGTERM) during a write: the write is undone, then the signal is
reported as :class:`Cancelled`.

A store write streams N-Quads into one Oxigraph transaction. A signal that arrives while the store
still reads the stream makes the next read raise, so the transaction is never committed; one that
arrives after the last read (while Oxigraph commits) is undone right after by deleting exactly the
nodes just written. Either way the KB is as it was. (``kill -9`` cannot be caught; the transaction
itself covers it: all or nothing.)
"""

from __future__ import annotations

import os
import signal
import threading
import time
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
    """What :func:`deferred` saw: the signal that arrived, if any.

    Python runs a signal handler only at its next bytecode check, possibly a few instructions after
    a long C call (Oxigraph's commit) returned. So the window also reads the signal "wakeup fd",
    which the interpreter's C-level handler writes the moment the signal arrives: after a write
    returns, :meth:`arrived` knows for certain whether a signal came before that point."""

    def __init__(self, fd: int | None = None) -> None:
        self.signum: int | None = None
        self.handled = False            # whether our Python-level handler has run
        self._fd = fd

    def arrived(self) -> int | None:
        """The signal that arrived so far, if any."""
        if self._fd is not None:
            try:
                data = os.read(self._fd, 512)
            except (BlockingIOError, InterruptedError, OSError):
                data = b""
            for b in data:
                if b in SIGNALS and self.signum is None:
                    self.signum = b
        return self.signum

    def check(self) -> None:
        """Raise :class:`Cancelled` if a signal arrived (called between pieces of a write)."""
        signum = self.arrived()
        if signum is not None:
            raise Cancelled(signum)


@contextmanager
def deferred() -> Iterator[Window]:
    """Inside, SIGINT / SIGTERM only mark the window (``window.check()`` raises); the previous
    handlers come back on exit. Off the main thread signals cannot be handled, and nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield Window()
        return
    r, w = os.pipe()
    os.set_blocking(r, False)
    os.set_blocking(w, False)
    window = Window(r)

    def mark(signum, frame) -> None:
        window.handled = True
        if window.signum is None:
            window.signum = signum

    old = {s: signal.signal(s, mark) for s in SIGNALS}
    old_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    try:
        yield window
    finally:
        if window.arrived() is not None:    # let the pending Python-level handler run while it is
            deadline = time.monotonic() + 1.0   # still ours (a loop's jumps let the interpreter run it)
            while not window.handled and time.monotonic() < deadline:
                pass
        signal.set_wakeup_fd(old_fd)
        for s, h in old.items():
            signal.signal(s, h)
        os.close(r)
        os.close(w)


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
