"""Client threads for the HTTP benchmarks: start them, let them go at once, time them until they stop."""

from __future__ import annotations

import threading
import time
from typing import Callable


def timed_clients(clients: int, seconds: float, work: Callable[[int, Callable[[], float]], None],
                  at_start: Callable[[], None] | None = None) -> float:
    """Run ``work(i, ready)`` on ``clients`` threads; each sets itself up (its own HTTP client), then
    calls ``ready()``, which waits until every thread is ready and returns the ``perf_counter`` time
    to stop at, ``seconds`` on. ``at_start`` runs just before they are let go (a metrics snapshot).
    Returns the wall seconds from the release until the last thread ended."""
    barrier = threading.Barrier(clients + 1)
    stop_at = [0.0]

    def ready() -> float:
        barrier.wait()
        return stop_at[0]

    threads = [threading.Thread(target=work, args=(i, ready)) for i in range(clients)]
    for t in threads:
        t.start()
    if at_start is not None:
        at_start()
    stop_at[0] = time.perf_counter() + seconds
    t0 = time.perf_counter()
    barrier.wait()
    for t in threads:
        t.join()
    return time.perf_counter() - t0
