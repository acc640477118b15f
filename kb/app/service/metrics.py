"""Counters of the service for ``GET /metrics`` (Prometheus text exposition format)."""

from __future__ import annotations

import threading
import time
from collections import defaultdict

ROUTES = {"/health", "/metrics", "/observations", "/ask", "/search", "/sparql", "/reasoners", "/train",
          "/reload", "/openapi.json", "/docs"}


class Metrics:
    """Requests by path and status, time spent per path, asks and batched predict rounds."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.requests: dict[tuple[str, int], int] = defaultdict(int)
        self.seconds: dict[str, float] = defaultdict(float)
        self.asks = self.batches = 0
        self.started = time.time()

    def request(self, path: str, status: int, seconds: float) -> None:
        """Count one answered request (unknown paths count as ``other``, so a scan cannot grow the table)."""
        known = path if path in ROUTES else "other"
        with self.lock:
            self.requests[(known, status)] += 1
            self.seconds[known] += seconds

    def batch(self, size: int) -> None:
        """Count one batched predict round of ``size`` asks."""
        with self.lock:
            self.asks += size
            self.batches += 1

    def text(self, observations: int) -> str:
        """The exposition text; ``observations`` is the KB's current count."""
        lines = ["# HELP linkkb_requests_total HTTP requests by path and status.",
                 "# TYPE linkkb_requests_total counter"]
        with self.lock:
            for (path, status), n in sorted(self.requests.items()):
                lines.append(f'linkkb_requests_total{{path="{path}",status="{status}"}} {n}')
            lines += ["# HELP linkkb_request_seconds_total Time spent answering, by path.",
                      "# TYPE linkkb_request_seconds_total counter"]
            for path, s in sorted(self.seconds.items()):
                lines.append(f'linkkb_request_seconds_total{{path="{path}"}} {s:.6f}')
            lines += ["# HELP linkkb_asks_total Queries answered by /ask.", "# TYPE linkkb_asks_total counter",
                      f"linkkb_asks_total {self.asks}",
                      "# HELP linkkb_ask_batches_total Batched predict rounds (asks / batches = mean batch size).",
                      "# TYPE linkkb_ask_batches_total counter", f"linkkb_ask_batches_total {self.batches}"]
        lines += ["# HELP linkkb_observations Observations in the KB.", "# TYPE linkkb_observations gauge",
                  f"linkkb_observations {observations}",
                  "# HELP linkkb_uptime_seconds Seconds since the service started.",
                  "# TYPE linkkb_uptime_seconds gauge", f"linkkb_uptime_seconds {time.time() - self.started:.1f}"]
        return "\n".join(lines) + "\n"
