"""One owner, many readers: while a real ``linkkb serve --kb DIR`` runs, every CLI command works on the
same folder. Readers reach the facts through the server (and see its writes at once); writers get one
error naming the server; a record left by a killed server is ignored."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import httpx
import pytest

from linkkb import KnowledgeBase
from linkkb.app.cli import main
from linkkb.store.served import OWNER_FILE, ServedElsewhere, live_owner
from conftest import serve_kb
from servers import AUTH, TOKEN


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """A KB folder served by ``linkkb serve`` with a token; yields (folder, base URL, process)."""
    folder = tmp_path_factory.mktemp("served") / "kb"
    with serve_kb(folder, "--token", TOKEN, "--reasoner", "cooccur") as (base, proc):
        yield folder, base, proc


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_the_server_records_itself_for_the_folders_owner_only(served):
    folder, base, proc = served
    owner = live_owner(folder)
    assert owner == {"url": base, "pid": proc.pid, "token": TOKEN}
    assert (folder / OWNER_FILE).stat().st_mode & 0o077 == 0          # the token file: owner-only


@pytest.mark.parametrize("argv", [
    ["stats"],
    ["sparql", "SELECT (COUNT(?o) AS ?n) WHERE { ?o a lk:Observation }"],
    ["ask", "class=cup", "--target", "room", "--reasoner", "cooccur"],
    ["find", "class=cup", "--reasoner", "cooccur"],
    ["evaluate", "--reasoners", "cooccur", "--seeds", "1"],
    ["train", "--reasoner", "cooccur", "--no-progress"],
])
def test_every_reader_works_beside_the_server(served, capsys, argv):
    folder, _, _ = served
    t0 = time.monotonic()
    code, out, err = run_cli(capsys, *argv, "--kb", str(folder), "--lock-timeout", "0.5")
    assert code == 0, err
    assert "in use" not in err and time.monotonic() - t0 < 60
    if argv[0] == "sparql":
        assert out.split()[2] == "8"                                    # every observation, through the server


def test_export_beside_the_server_holds_every_observation(served, capsys, tmp_path):
    folder, _, _ = served
    code, _, err = run_cli(capsys, "export", str(tmp_path / "out.jsonl"), "--kb", str(folder), "--format", "jsonl")
    assert code == 0, err
    assert len((tmp_path / "out.jsonl").read_text().splitlines()) == 8


def test_a_reader_sees_what_the_server_just_stored(served, capsys):
    folder, base, _ = served
    r = httpx.post(base + "/observations", headers=AUTH, timeout=30,
                   json={"observations": [{"object_id": "9", "properties": {"class": "pan", "room": "kitchen"}}]})
    assert r.status_code == 201, r.text
    code, out, err = run_cli(capsys, "sparql", 'SELECT (COUNT(?o) AS ?n) WHERE { ?o lk:class ?c '
                             'FILTER(STRENDS(STR(?c), "/pan")) }', "--kb", str(folder))
    assert code == 0 and out.split()[2] == "1", out + err


@pytest.mark.parametrize("argv", [
    ["import", "{data}"],
    ["infer", "--reasoner", "cooccur"],
    ["sparql", "--update", "INSERT DATA { <urn:a> <urn:b> <urn:c> }"],
    ["serve", "--port", "0"],
])
def test_every_writer_gets_one_error_naming_the_server(served, capsys, tmp_path, argv):
    folder, base, proc = served
    data = tmp_path / "more.jsonl"
    data.write_text(json.dumps({"object_id": "x", "properties": [["class", "cup"]]}) + "\n")
    code, _, err = run_cli(capsys, *[a.replace("{data}", str(data)) for a in argv], "--kb", str(folder))
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and lines[-1] == (
        f"error: the KB at {folder} is served by linkkb serve (pid {proc.pid}) at {base}, which owns its store; "
        "write through it (POST /observations, POST /train, POST /sparql updates when it runs with "
        "--allow-updates) or stop it first"), err


def test_the_library_refuses_a_writer_too(served):
    folder, _, _ = served
    with pytest.raises(ServedElsewhere, match="served by linkkb serve"):
        KnowledgeBase(path=folder)


def test_a_killed_servers_record_is_ignored(tmp_path, capsys):
    folder = tmp_path / "kb"
    with serve_kb(folder, "--reasoner", "cooccur") as (_, proc):
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    assert (folder / OWNER_FILE).exists() and live_owner(folder) is None
    code, _, err = run_cli(capsys, "import", str(_one_row(tmp_path)), "--kb", str(folder))
    assert code == 0, err


def test_a_stopped_server_removes_its_record(tmp_path):
    folder = tmp_path / "kb"
    with serve_kb(folder, "--reasoner", "cooccur") as (_, proc):
        assert (folder / OWNER_FILE).exists()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert not (folder / OWNER_FILE).exists()


def _one_row(tmp_path):
    path = tmp_path / "one.jsonl"
    path.write_text(json.dumps({"object_id": "y", "properties": [["class", "cup"]]}) + "\n")
    return path


def test_serve_refuses_a_bad_port_or_token_before_it_serves(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "LINKKB_SERVE_TOKEN"}
    with socket_in_use() as port:
        for argv, want in ((["--port", "99999"], "error: argument --port: a port must be from 0 to 65535"),
                           (["--port", str(port)], f"error: port {port} on 127.0.0.1 is in use"),
                           (["--port", "0", "--token", "  "], "error: the token is blank")):
            r = subprocess.run([sys.executable, "-m", "linkkb.app.cli", "serve", *argv], capture_output=True,
                               text=True, timeout=120, env=env)
            assert r.returncode == 2 and want in r.stderr.strip().splitlines()[-1], r.stderr
            assert "serving" not in r.stderr and r.stderr.count("error:") == 1, r.stderr


class socket_in_use:
    """A loopback port some other socket listens on."""

    def __enter__(self) -> int:
        import socket

        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(1)
        return self.sock.getsockname()[1]

    def __exit__(self, *exc) -> None:
        self.sock.close()
