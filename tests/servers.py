"""Real servers for tests: ``oxigraph serve`` and ``linkkb serve`` on loopback, started and stopped here."""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import httpx
import pytest

TOKEN = "test-token-1"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def oxigraph_binary() -> str:
    """The oxigraph server binary, a test dependency (``make setup`` installs it): its absence fails
    the run, so that the server tests never pass by not running."""
    here = Path(sys.executable).with_name("oxigraph")
    found = str(here) if here.exists() else shutil.which("oxigraph")
    if found is None:
        pytest.fail("the oxigraph server binary is missing: install the test dependencies (make setup, "
                    "or pip install -e '.[test]')")
    return found


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port: int, proc: subprocess.Popen, what: str, timeout: float = 20.0) -> None:
    """Wait until something listens on 127.0.0.1:port; fail with the process's stderr if it exits."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
            pytest.fail(f"{what} exited with {proc.returncode}: {err}")
        with socket.socket() as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    stop(proc)
    pytest.fail(f"{what} did not listen on port {port} within {timeout} s")


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    for pipe in (proc.stdout, proc.stderr):
        if pipe is not None:
            pipe.close()


@contextlib.contextmanager
def oxigraph_serve(location: Path, union_default_graph: bool = True) -> Iterator[str]:
    """A real Oxigraph SPARQL server on a free loopback port; yields its base URL."""
    binary = oxigraph_binary()
    port = free_port()
    cmd = [binary, "serve", "--location", str(location), "--bind", f"127.0.0.1:{port}"]
    if union_default_graph:
        cmd.append("--union-default-graph")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_for_port(port, proc, "oxigraph serve")
        yield f"http://127.0.0.1:{port}"
    finally:
        stop(proc)


@contextlib.contextmanager
def serve_folder(folder: Path, *options: str) -> Iterator[tuple[str, subprocess.Popen]]:
    """``linkkb serve --kb folder *options`` on a free loopback port; yields (base URL, process) once
    healthy and stops the server after."""
    port = free_port()
    proc = start_server(["--kb", str(folder), *options], port)
    base = f"http://127.0.0.1:{port}"
    try:
        wait_healthy(base, proc)
        yield base, proc
    finally:
        stop(proc)


def start_server(args: list[str], port: int) -> subprocess.Popen:
    """A ``linkkb serve`` subprocess on loopback (one thread, no token from the environment)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.pop("LINKKB_SERVE_TOKEN", None)
    return subprocess.Popen([sys.executable, "-m", "linkkb.app.cli", "serve", "--quiet", "--port", str(port), *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)


def wait_healthy(base: str, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Wait until the server at base answers /health; fail with its stderr if it exits."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"linkkb serve exited with {proc.returncode}: {proc.stderr.read().decode()}")
        try:
            if httpx.get(base + "/health", timeout=1).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    stop(proc)
    pytest.fail("linkkb serve did not become healthy")
