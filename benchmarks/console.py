"""The console page's speed in a real browser: page load to a drawn object list, and an ask drawn after
typing, against a real ``linkkb serve`` on a KB of N time-stamped objects (the temporal household
world). Debian's Chromium, headless, driven by Selenium; times from the page's own clock
(``performance.mark`` when the list is drawn, and the last ``input`` event to the drawn answer).

    .venv/bin/python benchmarks/console.py                       # 1,000 objects -> docs/results/console.json
    .venv/bin/python benchmarks/console.py --screenshots docs/img # and a screenshot of each view

First load: the first page load after the server started and answered ``/console/status`` (which
builds the object index: one read of every observation, timed here as ``index_s``); the object
memory is fitted on that load's predicted-place request. Warm: later full loads.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from browser import chromium  # noqa: E402  (the tests' driver: Debian chromium, fresh profile)

TOKEN = "bench-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
ASKS = [("pairs", "class=cup material=glass"), ("pairs", "class=bowl color=white"), ("pairs", "class=pan"),
        ("words", "where is the red cup"), ("words", "find a clean glass bottle"), ("words", "the wooden spoon")]


def build_kb(folder: Path, n: int, seed: int) -> int:
    from linkkb import KnowledgeBase
    from linkkb.ontology.generators.temporal import TemporalHousehold

    obs, _, _ = TemporalHousehold(seed, n_objects=n).sample()
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe(obs)
    return len(obs)


def serve(folder: Path, port: int) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "linkkb.app.cli", "serve", "--kb", str(folder), "--port", str(port),
                             "--token", TOKEN, "--reasoner", "cooccur"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=env)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/health", timeout=1).status_code == 200:
                return proc
        except httpx.TransportError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("error: linkkb serve did not become healthy in 120 s")


def mark(driver, name: str, timeout: float = 60.0) -> float:
    """The time (ms since navigation) of the page's performance mark ``name``, once it is set."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        t = driver.execute_script(f"const m = performance.getEntriesByName('{name}'); return m.length ? m[0].startTime : null")
        if t is not None:
            return float(t)
        time.sleep(0.01)
    raise SystemExit(f"error: the page never set {name!r}")


def load_times(driver, base: str, runs: int, tag: str) -> list[dict]:
    out = []
    for i in range(runs):
        driver.get(f"{base}/?{tag}={i}#objects")                # a new address each time: a full load
        out.append({"list_drawn_ms": mark(driver, "objects-drawn"),
                    "predicted_drawn_ms": mark(driver, "predicted-drawn", timeout=600)})
    return out


def ask_times(driver, base: str, rounds: int) -> list[dict]:
    from selenium.webdriver.common.by import By

    driver.get(f"{base}/?ask#ask")
    box = None
    deadline = time.monotonic() + 30
    while box is None and time.monotonic() < deadline:
        found = driver.find_elements(By.ID, "ask-input")
        box = found[0] if found else time.sleep(0.05)
    out = []
    for r in range(rounds):
        for kind, text in ASKS:
            box.clear()
            driver.execute_script("window.__askDrawn = null")
            box.send_keys(text)
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                got = driver.execute_script("const d = window.__askDrawn; return d && d.text === arguments[0] ? "
                                            "[d.at, window.__lastInput] : null", text)
                if got:
                    break
                time.sleep(0.005)
            else:
                raise SystemExit(f"error: the ask {text!r} was never drawn")
            error = driver.find_elements(By.CSS_SELECTOR, "#ask-out .error")
            out.append({"kind": kind, "text": text, "round": r, "ms": got[0] - got[1], "error": bool(error)})
    return out


def screenshots(driver, base: str, folder: Path, object_id: str) -> list[str]:
    from selenium.webdriver.common.by import By

    folder.mkdir(parents=True, exist_ok=True)
    views = [("objects", "objects", "td.predicted"), ("object", f"object/{object_id}", "#joint-grid"),
             ("ask", "ask", None), ("home", f"home/{object_id}", "#search-order"),
             ("sparql", "sparql", "#sparql-text"), ("health", "health", "#health-models")]
    def wait(css: str) -> object:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            found = driver.find_elements(By.CSS_SELECTOR, css)
            if found:
                return found[0]
            time.sleep(0.05)
        raise SystemExit(f"error: {css!r} was never drawn")

    saved = []
    for name, view, ready in views:
        driver.get(f"{base}/?shot={name}#{view}")
        if name == "ask":
            wait("#ask-input").send_keys("where is the red cup")
            ready = "#joint-grid"
        if name == "sparql":
            wait("#sparql-run").click()
            ready = "#sparql-table"
        wait(ready)
        time.sleep(0.3)
        path = folder / f"console-{name}.png"
        driver.save_screenshot(str(path))
        saved.append(str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path))
    return saved


def shots_only(folder: Path, out: Path, port: int, work: Path) -> int:
    proc = serve(folder, port)
    base = f"http://127.0.0.1:{port}"
    driver = chromium(work / "profile")
    try:
        driver.get(base + "/health")
        driver.execute_script("localStorage.setItem('linkkb-console-token', arguments[0])", TOKEN)
        for path in screenshots(driver, base, out, "7"):
            print(path)
    finally:
        driver.quit()
        proc.kill()
        proc.wait()
    return 0


def summary(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "n": len(values)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--loads", type=int, default=5, help="warm page loads (after the cold one)")
    p.add_argument("--rounds", type=int, default=3, help="rounds over the asks")
    p.add_argument("--port", type=int, default=8791)
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "console.json")
    p.add_argument("--screenshots", type=Path, default=None, help="save a screenshot of each view here")
    p.add_argument("--reuse", type=Path, default=None, metavar="KB",
                   help="time this KB folder (one an earlier run built) instead of building one")
    p.add_argument("--shots-only", type=Path, default=None, metavar="KB",
                   help="only the screenshots, of this KB folder (no timing, no JSON)")
    args = p.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="linkkb-console-bench-"))
    if args.shots_only:
        return shots_only(args.shots_only, args.screenshots or ROOT / "docs" / "img", args.port, work)
    t0 = time.perf_counter()
    folder = args.reuse or work / "kb"
    if args.reuse is None:
        build_kb(folder, args.objects, args.seed)
    proc = serve(folder, args.port)
    base = f"http://127.0.0.1:{args.port}"
    t1 = time.perf_counter()
    counts = httpx.get(base + "/console/status", headers=AUTH, timeout=600).json()["counts"]
    index_s = time.perf_counter() - t1
    n_obs, args.objects = counts["observations"], counts["objects"]
    print(f"KB: {args.objects} objects, {n_obs} observations ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    driver = chromium(work / "profile")
    try:
        driver.get(base + "/health")
        driver.execute_script("localStorage.setItem('linkkb-console-token', arguments[0])", TOKEN)
        cold = load_times(driver, base, 1, "cold")[0]
        warm = load_times(driver, base, args.loads, "warm")
        asks = ask_times(driver, base, args.rounds)
        shots = screenshots(driver, base, args.screenshots, "7") if args.screenshots else []
        version = driver.capabilities.get("browserVersion")
    finally:
        driver.quit()
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:          # a request still computing: stop it for good
            proc.kill()
            proc.wait()
    result = {
        "objects": args.objects, "observations": n_obs, "seed": args.seed, "browser": f"chromium {version} headless",
        "machine": {"cores": os.cpu_count(), "python": platform.python_version(),
                    "note": "AMD EPYC VM, shared with other work (busy)"},
        "index_s": index_s, "cold": cold, "warm": {k: summary([w[k] for w in warm]) for k in ("list_drawn_ms", "predicted_drawn_ms")},
        "asks": {kind: summary([a["ms"] for a in asks if a["kind"] == kind]) for kind in ("pairs", "words")},
        "ask_errors": sum(a["error"] for a in asks), "ask_runs": asks, "screenshots": shots,
        "targets": {"list_drawn_ms": 1000, "ask_drawn_ms": 200},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"{'measure':<36} {'median ms':>10} {'min':>8} {'max':>8}")
    print(f"{'page load -> object list (cold)':<36} {cold['list_drawn_ms']:>10.0f}")
    for k, v in result["warm"].items():
        print(f"{'page load -> ' + k.replace('_ms', '') + ' (warm)':<36} {v['median']:>10.0f} {v['min']:>8.0f} {v['max']:>8.0f}")
    for k, v in result["asks"].items():
        print(f"{'typed -> ask drawn (' + k + ')':<36} {v['median']:>10.0f} {v['min']:>8.0f} {v['max']:>8.0f}")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
