"""Work that can be stopped: a function run in a forked worker process that is killed at its deadline.

A thread cannot be stopped from outside, so a SPARQL query or a joint ask that runs past its time
limit in a thread keeps a core busy until it ends on its own. :func:`run_stoppable` forks the
service's process (copy-on-write: the child sees the KB and its models as they are, without loading
anything), runs the function in the child, and sends its result (or its exception) back through a
pipe, pickled. Past the deadline the parent kills the child with SIGKILL, so its CPU use ends at once,
and answers 503. Only reads go there: whatever the child changes stays in the child.

The fork happens while the service's write lock is held, so no write is half-done in the copy.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import threading
import time
import warnings
from typing import Any, Callable, TypeVar

from linkkb.ontology import LinkKBError

from .core import ServiceError

T = TypeVar("T")
_READ = 1 << 16
WORKER_NICE = 10


def _child(fn: Callable[[], Any], w: int) -> None:
    """Run in the forked child: fn's result or exception, pickled, to ``w``; then exit at once. The
    child runs at a lower priority (nice 10), so the service's own requests get the CPU first."""
    try:
        try:
            os.nice(WORKER_NICE)
        except OSError:
            pass
        try:
            out: tuple = (True, fn())
        except BaseException as e:  # noqa: BLE001 - the parent re-raises it
            out = (False, e)
        try:
            data = pickle.dumps(out)
            pickle.loads(data)                      # an exception that cannot travel becomes one that can
        except Exception:
            e = out[1] if not out[0] else None
            status = 422 if isinstance(e, LinkKBError) else 500
            data = pickle.dumps((False, ServiceError(status, str(e) if e is not None else
                                                     "the worker's result could not be sent back")))
        view = memoryview(data)
        while view:
            view = view[os.write(w, view):]
    finally:
        os._exit(0)


def run_stoppable(fn: Callable[[], T], timeout: float | None, lock: Any, what: str = "the request",
                  fork: bool = True) -> T:
    """``fn()`` in a forked worker process; its return value (which must pickle) or its exception.

    ``lock`` (the service's write lock) is held while forking. Past ``timeout`` seconds (None: no
    limit) the worker is killed and :class:`ServiceError` 503 names ``what`` and the limit.
    ``fork=False`` (a remote store: its server does the work) calls ``fn()`` here, with no limit."""
    if not fork:
        return fn()
    r, w = os.pipe()
    with lock, warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)      # fork with threads: the child runs fn only
        pid = os.fork()
    if pid == 0:
        os.close(r)
        _child(fn, w)
    os.close(w)
    deadline = None if timeout is None else time.monotonic() + timeout
    chunks: list[bytes] = []
    try:
        while True:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                raise ServiceError(503, f"{what} ran longer than this server's limit of {timeout:g} s and was "
                                        "stopped; narrow it, or start the server with a larger --query-timeout")
            ready, _, _ = select.select([r], [], [], left)
            if not ready:
                continue
            chunk = os.read(r, _READ)
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(r)
        _end(pid)
    if not chunks:
        raise ServiceError(500, f"the worker answering {what} ended without an answer")
    ok, value = pickle.loads(b"".join(chunks))
    if ok:
        return value
    raise value


def _end(pid: int) -> None:
    """Kill the worker if it still runs and reap it (in the background if it does not end at once)."""
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        done, _ = os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        return
    if done == 0:
        threading.Thread(target=_reap, args=(pid,), daemon=True).start()


def _reap(pid: int) -> None:
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass
