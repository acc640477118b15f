"""Micro-batching of asks: whatever queued while the previous batch ran is answered together."""

from __future__ import annotations

import asyncio
from collections import defaultdict
from typing import Any

from linkkb.ontology import Query

MAX_BATCH = 512
#: A batch up to this size whose model is in memory is answered on the event loop itself.
HERE_BATCH = 16


class AskBatcher:
    """Answers concurrent asks together: whatever queued while the previous batch ran goes into one
    ``kb.ask_many`` per (reasoner, top_k). One client never waits for a timer.

    A small batch (up to ``HERE_BATCH``) whose model is already in memory, on a store whose readers
    take no lock, is answered on the event loop: a predict call holds the GIL for most of its brief
    run anyway, so a worker thread would not run beside the loop, and the hand-over to it and back
    (two thread wake-ups) cost more than the answer on a busy machine. A model that must be loaded
    or trained first, or a large batch, goes to a worker thread."""

    def __init__(self, service: Any) -> None:
        self.service = service
        self.queue: asyncio.Queue = asyncio.Queue()
        self.task: asyncio.Task | None = None

    def start(self) -> None:
        """Start the batching loop on the running event loop."""
        self.task = asyncio.get_running_loop().create_task(self._run())

    async def stop(self) -> None:
        """Stop the batching loop."""
        if self.task is not None:
            self.task.cancel()
            try:
                await self.task
            except asyncio.CancelledError:
                pass

    def _here(self, reasoner: str, size: int) -> bool:
        service = self.service
        return (size <= HERE_BATCH and service.kb.store.capabilities.snapshot_reads
                and service.kb.models.ready(reasoner))

    async def ask(self, query: Query, reasoner: str, top_k: int | None) -> Any:
        """The distribution answering ``query`` (raises the KB's error for this query alone)."""
        future = asyncio.get_running_loop().create_future()
        await self.queue.put((query, reasoner, top_k, future))
        return await future

    async def _run(self) -> None:
        from starlette.concurrency import run_in_threadpool

        while True:
            items = [await self.queue.get()]
            while not self.queue.empty() and len(items) < MAX_BATCH:
                items.append(self.queue.get_nowait())
            groups: dict[tuple, list] = defaultdict(list)
            for item in items:
                groups[(item[1], item[2])].append(item)
            for (reasoner, top_k), group in groups.items():
                try:
                    qs = [g[0] for g in group]
                    if self._here(reasoner, len(qs)):
                        results = self.service.answer_batch(qs, reasoner, top_k)
                    else:
                        results = await run_in_threadpool(self.service.answer_batch, qs, reasoner, top_k)
                except BaseException as e:  # noqa: BLE001 - every waiting request gets the error
                    results = [e] * len(group)
                for (_, _, _, future), result in zip(group, results):
                    if future.done():
                        continue
                    if isinstance(result, BaseException):
                        future.set_exception(result)
                    else:
                        future.set_result(result)
                self.service.metrics.batch(len(group))
