"""``make report``: write every figure of the README and docs/ from the recorded runs in docs/results/.

Each figure stands between markers in a Markdown file::

    <!-- report:NAME -->
    ...written by this script...
    <!-- /report:NAME -->

and NAME is a section below or in ``report_worlds.py`` (the generated worlds): a function of the results folder that returns the Markdown (a table,
usually) from the files the benchmarks wrote there (their JSON, or the text tables they printed). The
plots beside a table are drawn from the same files. ``--check`` writes nothing and exits 1 when a
marked block differs from what this script would write (``tests/test_report.py`` runs it).

Adding a result: record the run into docs/results/, add a function decorated with ``@section("name")``
that reads it, and put the markers where the figure belongs.

    .venv/bin/python benchmarks/report.py            # rewrite the marked blocks and the plots
    .venv/bin/python benchmarks/report.py --check    # exit 1 if README/docs are out of date
"""

from __future__ import annotations

import argparse
import difflib
import json
import re
import sys
from pathlib import Path

import report_worlds  # noqa: F401  (registers the sections on the generated worlds)
import report_memory  # noqa: F401  (registers the section on object memory in a new process)
import report_tracking_habits  # noqa: F401  (registers the section on object tracking with personal habits)
import report_warehouse  # noqa: F401  (registers the section on the warehouse domain)
import report_auto  # noqa: F401  (registers the sections on auto and the product worlds)
import report_sparql_speed  # noqa: F401  (registers the section on SPARQL beside oxigraph serve)
import report_operations  # noqa: F401  (registers the sections on remote limits, stats, signals, import time)
import report_console  # noqa: F401  (registers the section on the console page)
import report_graph_store  # noqa: F401  (registers the section on the W3C Graph Store Protocol tests)
from report_common import (DOCS, IMG, MARKER, RESULTS, ROOT, SECTIONS, first_table, markdown, mean, row, secs,
                           section, table_starting, text_tables)

# ---- the household world --------------------------------------------------------------------------

HOUSEHOLD_ROWS = [("link-ae", "household-missing-one.txt"), ("link-ar", "household-missing-one.txt"),
                  ("lca", "household-missing-one-lca.txt"), ("tucker-plus", "household-all-tasks.txt"),
                  ("tucker", "household-all-tasks.txt"), ("cooccur", "household-all-tasks.txt"),
                  ("prior", "household-all-tasks.txt"), ("bayes", "household-all-tasks.txt")]


def household(results: Path, name: str, table: str) -> dict[str, str]:
    """A reasoner's row of a household table, from the run that holds its current version."""
    source = dict(HOUSEHOLD_ROWS)[name]
    return row(table_starting(results / source, table), model=name)


@section("household-missing-one")
def household_missing_one(results: Path) -> str:
    bayes = mean(household(results, "bayes", "missing-one: MRR")["MRR"])
    rows = []
    for name, _ in HOUSEHOLD_ROWS:
        r = household(results, name, "missing-one: MRR")
        rows.append([name if name != "bayes" else "bayes (ceiling)", r["MRR"], r["H@1"].split(" ±")[0],
                     r["H@2"].split(" ±")[0], r["H@3"].split(" ±")[0], secs(r["train s"]),
                     f"{mean(r['MRR']) / bayes:.3f}" if name != "bayes" else "1"])
    return markdown(["model", "MRR", "H@1", "H@2", "H@3", "train s", "MRR / bayes"], rows)


PER_ROLE = ["class", "material", "color", "room", "location", "cleanliness", "dampness", "fullness"]
PER_ROLE_REASONERS = ["link-ae", "link-ar", "tucker-plus", "cooccur", "bayes"]


def per_role(results: Path) -> dict[str, dict[str, float]]:
    """role -> reasoner -> missing-one MRR % for every role, from the runs of the missing-one table."""
    out: dict[str, dict[str, float]] = {}
    for name in PER_ROLE_REASONERS:
        for r in table_starting(results / dict(HOUSEHOLD_ROWS)[name], "missing-one: MRR per target role"):
            out.setdefault(r["role"], {})[name] = float(r[name].split()[0])
    return out


@section("household-per-role")
def household_per_role(results: Path) -> str:
    table = per_role(results)
    rows = [[role] + [f"{table[role][n]:.1f} ({table[role][n] / table[role]['bayes']:.2f})"
                      for n in PER_ROLE_REASONERS[:-1]] + [f"{table[role]['bayes']:.1f}"] for role in PER_ROLE]
    return markdown(["role"] + PER_ROLE_REASONERS, rows)


@section("household-object-search")
def household_object_search(results: Path) -> str:
    rows = table_starting(results / "household-all-tasks.txt", "object search")
    keep = [("bayes", "product"), ("bayes", "joint"), ("link-ar", "product"), ("link-ar", "joint"),
            ("link-ae", "product"), ("cooccur", "product")]
    cols = ["H@1", "H@3", "Any@1", "Any@3"]
    return markdown(["reasoner", "scoring", "Hits@1", "Hits@3", "Hits_Any@1", "Hits_Any@3"],
                    [[m, s] + [row(rows, model=m, scores=s)[c] for c in cols] for m, s in keep])


def plot_household(results: Path) -> None:
    """docs/img/per_role_mrr.png and known_k.png from the runs of the household tables."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    table = per_role(results)
    roles = list(table)
    grid = np.array([[table[r][n] for n in PER_ROLE_REASONERS] for r in roles])
    fig, ax = plt.subplots(figsize=(6, 7))
    im = ax.imshow(grid, cmap="viridis", vmin=0, vmax=100, aspect="auto")
    ax.set_xticks(range(len(PER_ROLE_REASONERS)), PER_ROLE_REASONERS, rotation=30)
    ax.set_yticks(range(len(roles)), roles)
    for (i, j), v in np.ndenumerate(grid):
        ax.text(j, i, f"{v:.0f}", ha="center", va="center", color="w" if v < 60 else "k", fontsize=8)
    fig.colorbar(im, label="missing-one MRR %")
    ax.set_title("household world: MRR per target role (seeds 0-4)")
    fig.tight_layout()
    fig.savefig(IMG / "per_role_mrr.png", dpi=110)
    plt.close(fig)
    rows = table_starting(results / "household-all-tasks.txt", "known-k: MRR (%) per number")
    ks = [c for c in rows[0] if c.startswith("k=")]
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in rows:
        if r["model"] != "n (per seed)":
            ax.plot([int(k[2:]) for k in ks], [float(r[k]) for k in ks], marker="o", ms=3, label=r["model"])
    ax.set_xlabel("known pairs k")
    ax.set_ylabel("MRR %")
    ax.set_title("household world: known-k (seeds 0-4)")
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(IMG / "known_k.png", dpi=110)
    plt.close(fig)


# ---- speed --------------------------------------------------------------------------------------------

def speed_row(path: Path, name: str) -> dict[str, str]:
    """One reasoner's row of ``benchmarks/reasoners.py``'s summary table (whitespace-separated)."""
    head, *body = [line for line in path.read_text().splitlines() if line and not line.startswith("#")]
    keys = ["reasoner", "train s", "train cpu s", "to best s", "epochs/best", "p50 ms", "p90 ms", "q/s", "MRR",
            "ratio"]
    for line in body:
        if line.split()[0] == name:
            return dict(zip(keys, line.split()))
    raise KeyError(f"{path.name}: no row {name}")


@section("reasoners")
def reasoners_table(results: Path) -> str:
    ae, ar = (speed_row(results / "reasoners-speed.txt", n) for n in ("link-ae", "link-ar"))
    ar2 = speed_row(results / "reasoners-speed-2threads.txt", "link-ar")
    trained = {n: secs(household(results, n, "missing-one: MRR")["train s"])
               for n in ("lca", "tucker", "tucker-plus", "cooccur")}
    auto = json.loads((results / "auto-household-time.json").read_text())["household"]
    rows = [["`auto`", "the default of a plain `train`: picks among link-ar, link-ae, the paper recipe "
             "`link-ae-paper`, logreg, lca and their per-role blend on the KB's own objects (3 folds by object "
             "on a small KB)", f"{auto['ratio']:.1f}x link-ar's time, side by side (`auto-household-time.json`)"],
            ["`link-ae`", "LINK-AE: a transformer over the known role:value set, 1-N scoring; mixes in the "
             "`lca` and `logreg` experts where validation says they help", f"{ae['train s']} s (1 thread)"],
            ["`link-ar`", "LINK-AR: autoregressive two-stream transformer (chain-rule joints); the same experts",
             f"{ar['train s']} s (1 thread), {ar2['train s']} s (2)"],
            ["`lca`", "latent-class model: a mixture of independent role distributions, EM; numpy only",
             f"{trained['lca']} s"],
            ["`logreg`", "per-role multinomial logistic regression on the multi-hot knowns: the bar every "
             "learned reasoner must clear", "see `docs/results/worlds-test.txt`"],
            ["`tucker`, `tucker-plus`", "TuckER on class -> property triples; TuckER+ on every role pair",
             f"{trained['tucker']} s, {trained['tucker-plus']} s"],
            ["`cooccur`, `prior`, `random`", "counting baselines (no torch)", f"{trained['cooccur']} s"],
            ["`bayes`", "the exact posterior of the built-in and every generated world: the ceiling", "0 s"]]
    return markdown(["name", "what it is", "trains on household (2-core VM; `reasoners-speed.txt`, "
                     "`reasoners-speed-2threads.txt`, `household-all-tasks.txt`)"], rows)




DISK, RAW_DISK = "linkkb import --kb DIR (on disk)", "raw Store(path).bulk_load (on disk)"


def import_runs(results: Path) -> list[dict]:
    """The import runs by size: a 100k rerun (``scale-import-100k.json``) replaces the 100k entry of
    ``scale-import.json`` when it is there."""
    runs = {r["n"]: r for r in json.loads((results / "scale-import.json").read_text())["results"]}
    rerun = results / "scale-import-100k.json"
    if rerun.exists():
        runs.update({r["n"]: r for r in json.loads(rerun.read_text())["results"]})
    return [runs[n] for n in sorted(runs)]


def import_rows(results: Path) -> list[list[str]]:
    """The performance table's rows for `linkkb import` into a KB folder against raw bulk_load."""
    rows = []
    for r in import_runs(results):
        disk, raw = r[DISK], r[RAW_DISK]
        rows.append([f"`linkkb import --kb DIR`, {r['n']:,} observations (`scale-import*.txt`)",
                     f"{r['n'] / disk['s']:,.0f} obs/s, {raw['s'] / disk['s']:.2f}x raw on-disk `bulk_load` (wall), "
                     f"{raw['cpu'] / disk['cpu']:.2f}x (CPU); peak {disk['peak'] / 2**30:.2f} GiB",
                     "0.8x raw; 1.5 GB"])
    return rows


@section("scale-import")
def scale_import(results: Path) -> str:
    rows = []
    for r in import_runs(results):
        raw = r[RAW_DISK]
        for path, m in r.items():
            if not isinstance(m, dict):
                continue
            rows.append([f"{r['n']:,}", path, f"{m['s']:.1f}", f"{m['cpu']:.1f}", f"{m['peak'] / 2**30:.2f}",
                         f"{raw['s'] / m['s']:.2f}", f"{raw['cpu'] / m['cpu']:.2f}"])
    return markdown(["observations", "path", "wall s", "CPU s", "peak RSS GiB", "rate / raw on-disk (wall)",
                     "(CPU)"], rows) + "\n(`benchmarks/scale.py --import`; the machine and its load are in each file)\n"


@section("performance")
def performance(results: Path) -> str:
    ae, ar = (speed_row(results / "reasoners-speed.txt", n) for n in ("link-ae", "link-ar"))
    service = json.loads((results / "service.json").read_text())["rows"]
    s8 = next(r for r in service if r["reasoner"] == "link-ar" and r["clients"] == "8")
    s1 = next(r for r in service if r["reasoner"] == "link-ar" and r["clients"] == "1")
    cli = text_tables(results / "cli-latency.txt")
    ask = [row(rows, command="ask --kb DIR --reasoner link-ar")["median s"] for rows in cli.values()
           if any(r.get("command") == "ask --kb DIR --reasoner link-ar" for r in rows)]
    imp = next(line.split() for line in (results / "import-time.txt").read_text().splitlines()
               if line.startswith("import linkkb "))
    load = re.search(r"load average: ([\d.]+)", (results / "import-time.txt").read_text()).group(1)
    rows = [["`import linkkb` (`import-time.txt`)", f"{imp[2]} s at load {load}, no torch, no rdflib", "< 0.5 s"],
            ["train link-ae / link-ar, median of seeds 0-2 (`reasoners-speed.txt`)",
             f"{ae['train s']} s / {ar['train s']} s", "60 s / 30 s"],
            ["one query p50, same run", f"{ae['p50 ms']} ms / {ar['p50 ms']} ms", "1 ms"],
            ["batched queries, same run", f"{ae['q/s']} / {ar['q/s']} per s", "2,000 per s"],
            ["`linkkb ask --kb DIR --reasoner link-ar`, whole process (`cli-latency.txt`, 3 runs)",
             " / ".join(f"{float(a):.2f} s" for a in ask), "1.5 s"],
            ["HTTP asks, link-ar, 8 clients / p99 of one client (`service.json`)",
             f"{s8['rate']:.0f} per s / {s1['p99']:.1f} ms", "500 per s / 20 ms"],
            *import_rows(results)] + epoch_rows(results)
    return markdown(["what", "measured", "target"], rows)


def epoch_rows(results: Path) -> list[list[str]]:
    """The link-ar training rows: one epoch at 1M (three ways) and the training step."""
    out = []
    for name, what in (("scale-1m-epoch-one-pass.txt", "one pass, 1 process x 1 thread"),
                       ("scale-1m-epoch-ddp2-two-orders.txt", "two passes, 2 DDP processes"),
                       ("scale-1m-epoch-two-orders-2threads.txt", "two passes, 1 process x 2 threads")):
        r = first_table(results / name)[0]
        out.append([f"one link-ar epoch at 1M, {what} (`{name}`)",
                    f"{float(r['epoch wall s']) / 60:.1f} min, {r['ms/step']} ms a step", "10 min"])
    step = first_table(results / "train-step.txt")
    one = row(step, reasoner="link-ar", **{"torch threads": "1"})
    out.append(["link-ar training step, 1 thread: the reference layer / linkkb's (`train-step.txt`)",
                f"{one['reference ms/step']} / {one['current ms/step']} ms", ""])
    return out


TORCH_IMPORT = "python -c 'import torch'"


@section("sparql-standards")
def sparql_standards(results: Path) -> str:
    protocol = json.loads((results / "sparql-protocol.json").read_text())
    clients = json.loads((results / "sparql-clients.json").read_text())
    rows = []
    for server, run in protocol["servers"].items():
        got = run["summary"]
        matrix = clients["matrix"].get(server, {})
        ok = sum(v == "ok" for v in matrix.values())
        rows.append([f"`{server}`", f"{got['query']['passed']}/{got['query']['total']}",
                     f"{got['update']['passed']}/{got['update']['total']}",
                     f"{got['all']['passed']}/{got['all']['total']}", f"{ok}/{len(matrix)}"])
    return markdown(["server (same run, loopback)", "W3C protocol: query", "update", "all",
                     "client checks (SPARQLWrapper, rdflib, curl)"], rows) + \
        "\n(`sparql-protocol.json`: `python benchmarks/sparql_protocol.py`; `sparql-clients.json`: " \
        "`python benchmarks/sparql_clients.py`)\n"


@section("service")
def service_table(results: Path) -> str:
    run = json.loads((results / "service.json").read_text())
    rows = [[f"`{r['reasoner']}`", r["clients"].replace("+joint", " + a slow joint ask"), f"{r['rate']:.0f}",
             f"{r['p50']:.1f}", f"{r['p99']:.1f}"] for r in run["rows"]]
    gone = run.get("abandoned_query", {})
    note = ""
    if gone:
        note = (f"\nA query past `--query-timeout`: answered {gone.get('status', '?')} after "
                f"{gone.get('answered_s', 0):.1f} s; the server's CPU 2 s later: "
                f"{gone.get('cpu_percent_2s_after', 0):.1f} % of a core.\n")
    return markdown(["reasoner", "clients", "asks/s", "p50 ms", "p99 ms"], rows) + \
        f"\n({run['machine']}, load average {run['load_average_before']:.1f} before the run; " \
        f"`{run['command']}`)\n" + note


def tracking_table(results: Path, worlds: tuple[tuple[str, str], ...]) -> str:
    rows = []
    for world, name in worlds:
        run = json.loads((results / f"object-tracking-{world}-test.json").read_text())
        for b in run["pooled"]:
            t, f = b["temporal"]["mrr"], b["filter"]["mrr"]
            rows.append([name, b["bin"], b["n"], f"{t:.3f}", f"{b['last-seen']['mrr']:.3f}", f"{b['habit']['mrr']:.3f}",
                         f"{f:.3f}", f"{t / f:.3f}"])
    speed = json.loads((results / "object-memory-speed.json").read_text())
    return markdown(["worlds", "since last seen", "queries", "persistence MRR", "last-seen", "habit only",
                     "exact filter", "ratio to filter"], rows) + \
        (f"\n`kb.find` over {speed['objects']:,} known objects ({speed['observations']:,} observations): "
         f"{speed['find_ms']:.1f} ms median; an object-anchored ask {speed['ask_ms']:.2f} ms "
         f"(`object-tracking-*-test.json`, `object-memory-speed.json`)\n")


@section("object-tracking")
def object_tracking(results: Path) -> str:
    return tracking_table(results, (("family", "TEST family"),))


@section("object-tracking-all")
def object_tracking_all(results: Path) -> str:
    return tracking_table(results, (("family", "TEST family"), ("household", "household (TEST seeds)")))


@section("remote-import")
def remote_import(results: Path) -> str:
    run = json.loads((results / "remote-import.json").read_text())
    rows = []
    for r in run["results"]:
        by = {x["path"]: x for x in r["rows"]}
        rows.append([f"{r['observations']:,}", f"{r['triples']:,}"] +
                    [f"{by[p]['median_s']:.2f} s ({by[p]['ratio_to_post']:.2f}x)" for p in by])
    names = [x["path"] for x in run["results"][0]["rows"]]
    return markdown(["observations", "triples"] + names, rows) + \
        f"\n(median of {run['results'][0]['repeats']}, `{run['command']}`, {run['oxigraph']})\n"


@section("cli-latency")
def cli_latency(results: Path) -> str:
    runs = [rows for rows in text_tables(results / "cli-latency.txt").values()
            if any(r.get("command") == "ask --kb DIR --reasoner link-ar" for r in rows)]
    def cells(command: str) -> str:
        return ", ".join(f"{float(row(rows, command=command)['median s']):.3f} s" for rows in runs)
    return (f"Whole-process `linkkb ask --kb DIR --reasoner link-ar` (`benchmarks/cli_latency.py --runs 5`, "
            f"median of 5, {len(runs)} runs, `docs/results/cli-latency.txt`): {cells('ask --kb DIR --reasoner link-ar')}, "
            f"against {cells('same, LINKKB_TORCH_ANSWERS=1')} for the same stored model answered by torch and "
            f"{cells(TORCH_IMPORT)} for `import torch` alone.\n")


@section("language")
def language(results: Path) -> str:
    rows = first_table(results / "language.txt")
    cols = ["exact %", "targets %", "known %", "unknown %"]
    return markdown(["set", "n"] + cols, [[r["set"], r["n"]] + [r[c] for c in cols] for r in rows])


# ---- writing ------------------------------------------------------------------------------------------

def render(text: str, results: Path, where: str) -> str:
    """``text`` with every marked block rewritten by its section."""
    def body(m: re.Match) -> str:
        name = m.group("name")
        if name not in SECTIONS:
            raise SystemExit(f"{where}: no report section {name!r} (known: {', '.join(sorted(SECTIONS))})")
        return m.group(1) + SECTIONS[name](results) + m.group(4)
    return MARKER.sub(body, text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if a marked block is out of date")
    ap.add_argument("--results", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    stale = []
    for path in DOCS:
        text = path.read_text()
        new = render(text, args.results, path.name)
        if new == text:
            continue
        stale.append(path)
        if args.check:
            sys.stdout.writelines(difflib.unified_diff(text.splitlines(True), new.splitlines(True),
                                                       str(path.relative_to(ROOT)), "report"))
        else:
            path.write_text(new)
            print(f"wrote {path.relative_to(ROOT)}")
    if args.check:
        if stale:
            print(f"out of date: {', '.join(str(p.relative_to(ROOT)) for p in stale)}; run make report")
        return 1 if stale else 0
    plot_household(args.results)
    print(f"wrote {IMG.relative_to(ROOT)}/per_role_mrr.png, known_k.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
