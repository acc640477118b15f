"""Forked workers of the service (``linkkb.app.service.workers``): answers, errors, the time limit, and
a worker stuck on a lock it inherited from the fork, which is forked again instead of timing out."""

from __future__ import annotations

import os
import sys
import threading
import time

import pytest

from linkkb.app.service.core import ServiceError
from linkkb.app.service.workers import run_stoppable
from linkkb.ontology import DataFormatError

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork workers and /proc: Linux")


def test_the_answer_and_the_error_come_back_from_the_worker():
    def bad_row() -> None:
        raise DataFormatError("bad row")

    lock = threading.RLock()
    assert run_stoppable(lambda: os.getpid(), 10, lock) != os.getpid()
    with pytest.raises(DataFormatError, match="bad row"):
        run_stoppable(bad_row, 10, lock)


def test_a_worker_past_the_limit_is_stopped_with_503():
    start = time.monotonic()
    with pytest.raises(ServiceError) as e:
        run_stoppable(lambda: sum(range(10**12)), 1.0, threading.RLock(), "the busy loop")
    assert e.value.status == 503 and "the busy loop" in e.value.message
    assert time.monotonic() - start < 30        # stopped, not run to its end (hours)


def test_a_worker_stuck_on_an_inherited_lock_is_forked_again():
    # a lock that another thread of the parent holds at the fork stays held forever in the child,
    # as the store engine's locks do when one of its threads holds them at that moment
    held, taken = threading.Lock(), threading.Event()

    def holder() -> None:
        with held:
            taken.set()
            time.sleep(0.5)

    thread = threading.Thread(target=holder)
    thread.start()
    taken.wait()

    def needs_the_lock() -> str:
        with held:
            return "answered"

    try:
        assert run_stoppable(needs_the_lock, 20, threading.RLock()) == "answered"
    finally:
        thread.join()
