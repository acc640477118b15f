"""Work that can be stopped: a function run in a forked worker process that is killed at its deadline.

A thread cannot be stopped from outside, so a SPARQL query or a joint ask that runs past its time
limit in a thread keeps a core busy until it ends on its own. :func:`run_stoppable` forks the
service's process (copy-on-write: the child sees the KB and its models as they are, without loading
anything), runs the function in the child, and sends its result (or its exception) back through a
pipe, pickled. Past the deadline the parent kills the child with SIGKILL, so its CPU use ends at once,
and answers 503. Only reads go there: whatever the child changes stays in the child.

The fork happens while the service's write lock is held, so no write is half-done in the copy.

The store engine (RocksDB) is not fork-safe: a child forked while one of the engine's background
threads holds a lock (a flush or compaction scheduling step) waits for that lock forever, since the
thread that would release it does not exist in the child. Such a child is recognised by making no
progress: it neither uses CPU nor sends anything for ``STUCK_AFTER`` seconds while none of its
threads is runnable. It is killed and forked again (at most ``FORKS`` times); a query that works
always uses CPU, so it is never taken for a stuck one (on systems without ``/proc`` the check is off).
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

from linkkb.app.service.core import ServiceError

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
                  fork: bool = True, deadline: float | None = None) -> T:
    """``fn()`` in a forked worker process; its return value (which must pickle) or its exception.

    ``lock`` (the service's write lock) is held while forking. Past ``timeout`` seconds (None: no
    limit) the worker is killed and :class:`ServiceError` 503 names ``what`` and the limit; a worker
    stuck on a lock it inherited is forked again (see the module doc).
    ``fork=False`` (a remote store: its server does the work) calls ``fn()`` here, with no limit.
    ``deadline`` (``time.monotonic()`` seconds) replaces now + ``timeout``, which messages still name."""
    if not fork:
        return fn()
    if deadline is None:            # else: a deadline set earlier (a query that waited for its worker)
        deadline = None if timeout is None else time.monotonic() + timeout
    for attempt in range(FORKS):
        chunks = _answer(fn, lock, deadline, what, timeout, last=attempt == FORKS - 1)
        if chunks is not None:
            break
        time.sleep(0.05 * (attempt + 1))        # the parent's engine thread releases its lock
    if not chunks:
        raise ServiceError(500, f"the worker answering {what} ended without an answer")
    ok, value = pickle.loads(b"".join(chunks))
    if ok:
        return value
    raise value


#: Forks of one request at most, when a worker is stuck on an inherited lock.
FORKS = 4
#: Seconds without CPU use, output or a runnable thread after which a worker counts as stuck.
STUCK_AFTER = 1.0


def _answer(fn: Callable[[], Any], lock: Any, deadline: float | None, what: str, timeout: float | None,
            last: bool) -> list[bytes] | None:
    """The pickled answer of one forked worker, or None when it got stuck (never on the ``last`` try)."""
    r, w = os.pipe()
    with lock, warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)      # fork with threads: the child runs fn only
        pid = os.fork()
    if pid == 0:
        os.close(r)
        _child(fn, w)
    os.close(w)
    chunks: list[bytes] = []
    progress = Progress(pid)
    try:
        while True:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                raise ServiceError(503, f"{what} ran longer than this server's limit of {timeout:g} s and was "
                                        "stopped; narrow it, or start the server with a larger --query-timeout")
            ready, _, _ = select.select([r], [], [], min(left, CHECK_EVERY) if left is not None else CHECK_EVERY)
            if not ready:
                if not last and progress.stuck():
                    return None
                continue
            chunk = os.read(r, _READ)
            if not chunk:
                return chunks
            chunks.append(chunk)
            progress.saw_output()
    finally:
        os.close(r)
        _end(pid)


#: Seconds between two looks at a waiting worker.
CHECK_EVERY = 0.25


class Progress:
    """Whether a worker process makes progress: CPU time (from ``/proc``), output, runnable threads."""

    def __init__(self, pid: int) -> None:
        self.pid, self.cpu, self.since = pid, -1, time.monotonic()

    def saw_output(self) -> None:
        self.since = time.monotonic()

    def stuck(self) -> bool:
        """True once the worker has used no CPU, sent nothing and had no runnable thread for
        ``STUCK_AFTER`` s; False where ``/proc`` cannot tell."""
        state = _threads_state(self.pid)
        if state is None:
            return False
        cpu, runnable = state
        if cpu != self.cpu or runnable:
            self.cpu, self.since = cpu, time.monotonic()
            return False
        return time.monotonic() - self.since >= STUCK_AFTER


def _threads_state(pid: int) -> tuple[int, bool] | None:
    """(CPU ticks of all threads, whether one is running or in disk wait) of a process, from /proc."""
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
        total, runnable = 0, False
        for tid in tasks:
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += int(fields[11]) + int(fields[12])          # utime, stime
            runnable = runnable or fields[0] in ("R", "D")
        return total, runnable
    except (OSError, ValueError, IndexError):
        return None


#: Seconds to wait for a killed worker to be gone before the pool thread goes on (then reaped later).
GONE_WITHIN = 10.0


def _end(pid: int) -> None:
    """Kill the worker if it still runs and reap it. The pool thread waits (up to ``GONE_WITHIN``)
    until it is gone, so that a next fork never runs beside a dying one: the worker processes stay
    within the pool's size; one that takes longer is reaped in the background."""
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    until = time.monotonic() + GONE_WITHIN
    while True:
        try:
            done, _ = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            return
        if done != 0:
            return
        if time.monotonic() >= until:
            break
        time.sleep(0.005)
    threading.Thread(target=_reap, args=(pid,), daemon=True).start()


def _reap(pid: int) -> None:
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass
