"""SPARQL queries in a bounded pool of threads, their answers streamed as they are written.

- **Bounded.** ``--workers N`` threads answer queries (the engine releases the GIL while it
  evaluates, so they run beside the asks, which have threads of their own); at most ``--queue M``
  more wait. A query past that is answered 503 at once with ``Retry-After``, so a burst of slow
  queries neither starts unbounded work nor delays the asks.
- **Streamed.** A worker hands the engine's lazy answer to pyoxigraph's writer with a
  :class:`ChunkStream` as its file: chunks of ``CHUNK`` bytes (the first ``FIRST_CHUNK``) go to the
  event loop as they are written, at most ``WINDOW`` chunks ahead of the client, so a slow client holds back the engine
  rather than filling memory. An answer within one chunk is handed over once, whole (most answers:
  one wake-up of the event loop instead of three).
- **Stopped.** Each query has a deadline (``--query-timeout``, or a smaller per-request ``timeout``).
  A query still queued at its deadline never starts; a running one is stopped at its next write
  (the writer raises, which ends the engine's evaluation), and so is one whose client went away.
  Before the first chunk the client gets 503; after it, the connection is cut (a truncated answer is
  never passed off as complete).
"""

from __future__ import annotations

import asyncio
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable

from linkkb.app.service.core import ServiceError

CHUNK = 64 << 10
FIRST_CHUNK = 16 << 10          # the first goes sooner: a large answer's first byte waits for less
WINDOW = 16


class Stopped(Exception):
    """The answer is no longer wanted: its deadline passed or its client went away."""


class AnswerCut(Exception):
    """An answer that cannot be finished after it started: the connection is cut, so that the client
    never takes a truncated answer for a complete one (logged as one line, see :mod:`.listen`)."""


class QueryPool:
    """``workers`` threads and room for ``queue`` waiting queries (503 with Retry-After past that)."""

    def __init__(self, workers: int, queue: int) -> None:
        self.workers, self.queue = workers, queue
        self.executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="linkkb-sparql")
        self._lock = threading.Lock()
        self.admitted = 0                        # running or waiting

    def submit(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` on a worker thread, or raise 503 when the pool and its queue are full."""
        with self._lock:
            if self.admitted >= self.workers + self.queue:
                raise ServiceError(503, f"every SPARQL worker is busy ({self.workers} running, {self.queue} "
                                        "waiting); retry shortly", None, headers={"Retry-After": "1"})
            self.admitted += 1
        try:
            self.executor.submit(self._run, fn)
        except RuntimeError:                     # shut down
            self._done()
            raise ServiceError(503, "the service is stopping", None) from None

    def _run(self, fn: Callable[[], None]) -> None:
        try:
            fn()
        finally:
            self._done()

    def _done(self) -> None:
        with self._lock:
            self.admitted -= 1

    def shutdown(self) -> None:
        self.executor.shutdown(wait=False, cancel_futures=True)


class ChunkStream:
    """The file a worker writes an answer to, read by the event loop (see the module doc).

    The worker calls :meth:`start` (the media type), ``write`` (through pyoxigraph), then
    :meth:`end` or :meth:`fail`; the loop reads ``(kind, value)`` items with :meth:`get`: one
    ``("whole", (media type, body))`` for an answer within one chunk, else ``("start", media type)``,
    ``("data", bytes)`` items and ``("end", None)``; ``("error", exception)`` instead of any of them."""

    def __init__(self, loop: asyncio.AbstractEventLoop, deadline: float) -> None:
        self.loop, self.deadline = loop, deadline
        self.items: asyncio.Queue = asyncio.Queue()
        self.window = threading.Semaphore(WINDOW)
        self.cancelled = False
        self.buffer = bytearray()
        self.media_type = "application/octet-stream"
        self.sent = 0                            # chunks handed over

    # ---- the worker's side ------------------------------------------------------------------
    def check(self) -> None:
        """Raise :class:`Stopped` when the answer is no longer wanted."""
        if self.cancelled or time.monotonic() > self.deadline:
            raise Stopped()

    def start(self, media_type: str) -> None:
        self.media_type = media_type

    def write(self, data: bytes) -> int:
        self.check()
        self.buffer += data
        if len(self.buffer) >= (CHUNK if self.sent else FIRST_CHUNK):
            self._hand_over()
        return len(data)

    def flush(self) -> None:
        """Nothing: pyoxigraph's writers flush their output at the end, and a chunk handed over then
        would turn an answer of one chunk into a streamed one (three hand-overs instead of one)."""

    def _hand_over(self) -> None:
        if not self.sent:
            self._put(("start", self.media_type))
        if self.buffer:
            chunk, self.buffer = bytes(self.buffer), bytearray()
            while not self.window.acquire(timeout=0.1):
                self.check()
            self._put(("data", chunk))
        self.sent += 1

    def end(self) -> None:
        if not self.sent:               # all of it fits one chunk: one hand-over, answered whole
            self._put(("whole", (self.media_type, bytes(self.buffer))))
            return
        self._hand_over()
        self._put(("end", None))

    def fail(self, error: BaseException) -> None:
        self._put(("error", error))

    def _put(self, item: tuple) -> None:
        try:
            self.loop.call_soon_threadsafe(self.items.put_nowait, item)
        except RuntimeError:                     # the loop is closed: nobody reads any more
            raise Stopped() from None

    # ---- the event loop's side --------------------------------------------------------------
    async def get(self) -> tuple[str, Any]:
        """The next item; :class:`Stopped` once the deadline has passed."""
        left = self.deadline - time.monotonic()
        try:
            item = await asyncio.wait_for(self.items.get(), timeout=max(left, 0.0))
        except asyncio.TimeoutError:
            self.cancelled = True
            raise Stopped() from None
        if item[0] == "data":
            self.window.release()
        return item

    def cancel(self) -> None:
        self.cancelled = True
