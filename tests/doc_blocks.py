"""The code blocks of the documentation, and a runner that executes one document's blocks in order.

A fenced block's language says what it is: ``python`` blocks are executed (one namespace per
document, like a notebook), ``sh`` / ``bash`` blocks are run by bash (``-e -o pipefail``) with the
environment's ``linkkb`` first on PATH, and ``text`` / ``json`` / ``toml`` blocks are content, not
code (``turtle``, ``sparql``, ``yaml``, ... too). Every document runs in a fresh temporary folder
of its own, with no ``LINKKB_*`` variable set but its own ``LINKKB_HOME``. An HTML comment on the line just
before a fence changes that:

- ``<!-- doc-test: skip: REASON -->``: an illustrative block (a deployment, a placeholder), not run;
- ``<!-- doc-test: slow: REASON -->``: run only when ``LINKKB_DOC_TESTS=all`` (minutes of training);
- ``<!-- doc-test: serve -->``: the block starts a server that does not exit: it runs in the
  background until the end of its section (the next heading), and the next blocks run once its
  port listens;
- ``<!-- doc-test: server: COMMAND -->``: COMMAND is started the same way before the block runs (a
  server the block needs but the document does not start itself);
- ``<!-- doc-test: checkout -->``: the block reads the checkout's files ("from a fresh checkout"):
  the document's folder gets links to the checkout's ``ontology/`` and ``examples/`` first;
- ``<!-- doc-test: output -->`` on a text block: every line of it must appear in what the run block
  before it printed.

A server's port (``--port N``, ``--bind HOST:N``, ``linkkb serve``'s 8000 when none is given) is
replaced by a free one, in its command and in every later block (``127.0.0.1:N``, ``localhost:N``).

``python tests/doc_blocks.py BLOCKS.json RESULTS.json`` runs the blocks a test wrote and records
each one's status and output, so a test process never imports what the docs import.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN_LANGUAGES = {"python": "python", "sh": "sh", "bash": "sh"}
TEXT_LANGUAGES = {"text", "json", "jsonl", "toml", "turtle", "ttl", "sparql", "yaml", "csv"}
_FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", re.S | re.M)
_MARK = re.compile(r"<!--\s*doc-test:\s*(skip|slow|serve|server|output|checkout)\s*(?::\s*(.*?))?\s*-->\s*$")


@dataclass
class Block:
    """One fenced block: where it is, its language, what the runner does with it."""

    file: str
    line: int
    language: str
    code: str
    action: str            # python, sh, text, output, skip, slow, serve
    note: str = ""         # the reason of a skip / slow mark, the command of a server mark
    section: int = 0       # how many headings come before it: servers stop when it changes


def documents() -> list[Path]:
    """README.md and every docs/*.md."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of one document with their marks (see the module doc). A block with no
    language, or an unknown one, is an error: every block must say what it is."""
    text = path.read_text(encoding="utf-8")
    name = str(path.relative_to(ROOT))
    out, section, prose_from = [], 0, 0
    for m in _FENCE.finditer(text):
        section += len(re.findall(r"^#{1,6} ", text[prose_from:m.start()], re.M))
        prose_from = m.end()
        line = text.count("\n", 0, m.start()) + 1
        before = text[:m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        mark = _MARK.search(before)
        language = m.group(1).strip().lower()
        kind, note = (mark.group(1), mark.group(2) or "") if mark else ("", "")
        if language in RUN_LANGUAGES:
            action = RUN_LANGUAGES[language]
        elif language in TEXT_LANGUAGES:
            action = "text"
        else:
            raise ValueError(f"{name}:{line}: a code block needs a language (python, sh, or content: text, json, turtle, ...), "
                             f"got {language!r}")
        if kind in ("skip", "slow"):
            if not note:
                raise ValueError(f"{name}:{line}: a doc-test: {kind} mark needs a reason (doc-test: {kind}: why)")
            action = kind
        elif kind == "output":
            if action != "text":
                raise ValueError(f"{name}:{line}: doc-test: output marks a text block (the output of the one before)")
            action = "output"
        elif kind == "serve":
            action = "serve"
        elif kind == "checkout":
            note = "checkout"
        elif kind == "server" and not note:
            raise ValueError(f"{name}:{line}: doc-test: server needs the command that starts the server")
        out.append(Block(name, line, language, m.group(2), action, note if kind != "serve" else "", section))
        if kind == "server":
            out[-1].note = "server: " + note
    return out


# ---- the runner (a process of its own) ----------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Ports:
    """The free ports that replace the documents' fixed ones."""

    def __init__(self) -> None:
        self.map: dict[str, str] = {}

    def server(self, command: str) -> tuple[str, list[int]]:
        """The command with its ports replaced, and the ports it will listen on."""
        found = re.findall(r"--port[ =](\d+)|--bind[ =][\w.]+:(\d+)", command)
        ports = [a or b for a, b in found]
        if re.search(r"\blinkkb serve\b", command) and not re.search(r"--port\b", command):
            ports.append("8000")
            command = re.sub(r"\blinkkb serve\b", "linkkb serve --port 8000", command)
        for p in ports:
            self.map.setdefault(p, str(_free_port()))
        return self.rewrite(command).replace("--bind 0.0.0.0:", "--bind 127.0.0.1:"), [int(self.map[p]) for p in ports]

    def rewrite(self, code: str) -> str:
        for old, new in self.map.items():
            code = re.sub(rf"(--port[ =]|(?:127\.0\.0\.1|localhost|0\.0\.0\.0):){old}\b", rf"\g<1>{new}", code)
        return code


def _wait(port: int, proc: subprocess.Popen, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return f"the server exited with {proc.returncode} before it listened on {port}"
        with socket.socket() as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return ""
        time.sleep(0.1)
    return f"the server did not listen on {port} within {timeout:g} s"


def _sh(code: str, env: dict, timeout: float) -> tuple[bool, str]:
    try:
        done = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", code], env=env, capture_output=True, text=True,
                              timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as e:
        return False, f"{e.stdout or ''}{e.stderr or ''}\ntimed out after {timeout:g} s"
    return done.returncode == 0, done.stdout + done.stderr + (f"\nexit code {done.returncode}" if done.returncode else "")


def _python(code: str, where: str, namespace: dict) -> tuple[bool, str]:
    buf = io.StringIO()
    try:
        with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
            exec(compile(code, where, "exec"), namespace)
    except BaseException:          # the block's own failure, reported with its traceback
        return False, buf.getvalue() + traceback.format_exc()
    return True, buf.getvalue()


def run(items: list[dict], env: dict, timeout: float = 900.0) -> list[dict]:
    """Run one document's blocks in order in the current folder; stop at the first failure."""
    ports, servers, namespace, results = Ports(), [], {"__name__": "__doc__"}, []
    os.environ.update(env)

    def start(command: str) -> tuple[bool, str]:
        command, listen = ports.server(command)
        log = Path(f".server-{len(servers)}.log")
        with log.open("w") as err:
            proc = subprocess.Popen(["bash", "-c", command], env=env, stdout=err, stderr=err, start_new_session=True)
        servers.append(proc)
        problems = [p for p in (_wait(port, proc) for port in listen) if p]
        return not problems, "; ".join(problems) + (f" ({command}):\n{log.read_text()[-2000:]}" if problems else "")

    section = None
    try:
        for b in (Block(**d) for d in items):
            if b.section != section:
                _stop(servers)
                section = b.section
            where = f"{b.file}:{b.line}"
            t0 = time.monotonic()
            if b.note == "checkout":
                for name in ("ontology", "examples"):
                    if not Path(name).exists():
                        Path(name).symlink_to(ROOT / name, target_is_directory=True)
            ok, out = start(b.note[len("server: "):]) if b.note.startswith("server: ") else (True, "")
            if ok and b.action == "serve":
                ok, out = start(b.code)
            elif ok and b.action == "python":
                ok, out = _python(ports.rewrite(b.code), where, namespace)
            elif ok and b.action == "sh":
                ok, out = _sh(ports.rewrite(b.code), env, timeout)
            results.append({"where": where, "action": b.action, "ok": ok, "output": out,
                            "seconds": round(time.monotonic() - t0, 1)})
            if not ok:
                break
    finally:
        _stop(servers)
    return results


def _stop(servers: list[subprocess.Popen]) -> None:
    """Stop the servers (their whole process groups) and forget them."""
    for proc in servers:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    servers.clear()


def main(argv: list[str]) -> int:
    spec = json.loads(Path(argv[0]).read_text())
    results = run(spec["blocks"], spec["env"], spec.get("timeout", 900.0))
    Path(argv[1]).write_text(json.dumps(results))
    return 0


def as_dicts(items: list[Block]) -> list[dict]:
    return [asdict(b) for b in items]


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
