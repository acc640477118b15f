"""What no single request may do to a real ``linkkb serve``: keep a core busy past its time limit, hold
the other asks behind a slow joint ask, enumerate an unbounded joint, store a retried batch twice,
load a model from outside the KB folder, or answer a page of a rebinding web site."""

from __future__ import annotations

import socket
import threading
import time

import httpx
import psutil
import pytest

from conftest import serve_kb
from servers import AUTH, TOKEN

TIMEOUT = 3
CARTESIAN = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l . ?m ?n2 ?o }"
SLOW_JOINT = {"known": {}, "target": ["room", "location", "color", "class", "material"], "top_k": 3,
              "reasoner": "cooccur"}


@pytest.fixture(scope="module")
def limited(tmp_path_factory):
    folder = tmp_path_factory.mktemp("limited") / "kb"
    options = ("--token", TOKEN, "--reasoner", "cooccur", "--query-timeout", str(TIMEOUT), "--max-joint", "10000000")
    with serve_kb(folder, *options) as (base, proc), httpx.Client(base_url=base, headers=AUTH, timeout=60) as client:
        client.post("/train", json={"reasoner": "cooccur"}).raise_for_status()
        yield client, proc, folder, int(base.rsplit(":", 1)[1])


def cpu_seconds(proc: psutil.Process) -> float:
    """CPU time of the server and of every process it started."""
    total = 0.0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.NoSuchProcess:
            pass
    return total


def test_a_query_past_its_timeout_stops_using_cpu(limited):
    client, proc, _, _ = limited
    server = psutil.Process(proc.pid)
    r = client.get("/sparql", params={"query": CARTESIAN})
    assert r.status_code == 503 and f"{TIMEOUT} s" in r.json()["error"]
    time.sleep(1.0)                                 # the worker is killed at the timeout, not later
    assert server.children(recursive=True) == []
    before = cpu_seconds(server)
    time.sleep(2.0)
    assert cpu_seconds(server) - before < 0.5       # idle: the abandoned query used no more CPU


def test_a_slow_joint_ask_does_not_hold_simple_asks(limited):
    client, proc, _, _ = limited
    slow: list[httpx.Response] = []
    worker = threading.Thread(target=lambda: slow.append(client.post("/ask", json=SLOW_JOINT)))
    worker.start()
    time.sleep(0.5)
    waits = []
    with httpx.Client(base_url=str(client.base_url), headers=AUTH, timeout=60) as other:
        while worker.is_alive() and len(waits) < 200:
            t0 = time.perf_counter()
            r = other.post("/ask", json={"known": {"class": "cup"}, "target": "room", "reasoner": "cooccur"})
            waits.append(time.perf_counter() - t0)
            assert r.status_code == 200, r.text
    worker.join()
    assert slow[0].status_code == 503 and "joint ask" in slow[0].json()["error"]   # stopped at the limit
    assert len(waits) >= 5 and max(waits) < TIMEOUT / 2      # none waited for the slow one (generous bound)


def test_a_joint_query_over_the_budget_is_422(limited):
    client, _, _, _ = limited
    r = client.post("/ask", json={**SLOW_JOINT, "target": SLOW_JOINT["target"] + ["size", "shape"]})
    assert r.status_code == 422 and r.json()["field"] == "target" and "--max-joint" in r.json()["error"]


def test_a_retried_batch_is_stored_once(limited):
    client, _, _, port = limited
    total = lambda: client.get("/observations").json()["total"]  # noqa: E731
    before = total()
    batch = b'{"observations": [{"properties": {"class": "cup"}, "object_id": "retry-1"}, ' \
            b'{"properties": {"class": "bowl"}, "object_id": "retry-2"}]}'
    head = (f"POST /observations HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nAuthorization: Bearer {TOKEN}\r\n"
            f"Content-Type: application/json\r\nIdempotency-Key: batch-7\r\nContent-Length: {len(batch)}\r\n"
            "Connection: close\r\n\r\n").encode()
    with socket.create_connection(("127.0.0.1", port)) as s:      # the response is lost: never read
        s.sendall(head + batch)
    deadline = time.monotonic() + 30
    while total() != before + 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert total() == before + 2
    r = client.post("/observations", content=batch, headers={"Content-Type": "application/json",
                                                             "Idempotency-Key": "batch-7"})
    assert r.status_code == 201 and r.headers["idempotent-replayed"] == "true" and r.json()["added"] == 2
    assert total() == before + 2                                   # the retry stored nothing
    other = client.post("/observations", json={"observations": [{"properties": {"class": "cup"}}]},
                        headers={"Idempotency-Key": "batch-7"})
    assert other.status_code == 422 and other.json()["field"] == "Idempotency-Key"


def test_host_header_must_name_the_served_address(limited):
    client, _, _, port = limited
    base = str(client.base_url)
    assert httpx.get(base + "/health", headers={"Host": f"localhost:{port}"}).status_code == 200
    r = httpx.get(base + "/health", headers={"Host": "rebind.example.com"})
    assert r.status_code == 400 and "127.0.0.1" in r.json()["error"]


def test_reload_loads_only_from_the_kb_models_folder(limited, tmp_path):
    client, _, folder, _ = limited
    assert client.post("/reload", json={"model_dir": "cooccur"}).status_code == 200
    for outside in [str(tmp_path), "../../", str(folder / "models" / ".." / "kb.json"), "/etc"]:
        r = client.post("/reload", json={"model_dir": outside})
        assert r.status_code == 403 and r.json()["field"] == "model_dir" and "models" in r.json()["error"]
    assert httpx.post(str(client.base_url) + "/reload", json={}).status_code == 401    # the token, always


def test_paging_and_ids_are_checked(limited):
    client, _, _, _ = limited
    for params, field in [({"limit": -1}, "limit"), ({"offset": -5}, "offset")]:
        r = client.get("/observations", params=params)
        assert r.status_code == 422 and r.json()["field"] == field
    for bad in [True, 1.5, "  "]:
        r = client.post("/observations", json={"observations": [{"properties": {"class": "cup"}, "object_id": bad}]})
        assert r.status_code == 422 and r.json()["field"] == "observations.0.object_id", (bad, r.text)
    assert client.post("/train", json={"seed": False}).json()["field"] == "seed"
    assert client.post("/ask", json={"known": {"class": "cup"}, "target": "room", "top_k": True}).status_code == 422


def test_a_word_outside_the_alphabet_is_not_understood(limited):
    client, _, _, _ = limited
    r = client.post("/ask", json={"command": "find a сup"})           # a Cyrillic с
    assert r.status_code == 422 and r.json()["field"] == "command" and "сup" in r.json()["error"]
    r = client.post("/ask", json={"command": "find the " + "x" * 100_000})
    assert r.status_code == 422 and len(r.json()["error"]) < 1000
