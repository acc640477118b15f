"""The whole path at scale: generate, import, read back, train one link-ar epoch, answer 10k queries.

For each size (default 1k, 10k, 100k, 1M observations; the built-in household world's generator with
proportionally more objects, about 15 situated instances each) a fresh subprocess runs:

1. **generate**: draw the world and stream it to a JSON Lines file, one observation at a time
   (the per-object draws are held; the instances are drawn and written lazily, in the generator's
   own order, so the file equals ``HouseholdWorld().sample(seed, n_objects, n)``).
2. **import**: stream that file into a KB (in-memory Oxigraph) with ``KnowledgeBase.import_file`` (the
   one import path, ``linkkb.io.ingest``): parse, validate, encode, N-Quads, never holding all observations.
3. **query**: the wet-objects-per-room SPARQL query through the KB and, interleaved with it, pyoxigraph's
   own ``query`` call on the same store (median of 5 each, wall and CPU): the KB's overhead side by side.
4. **read back**: the training Dataset streamed from the store (``linkkb.facts.dataset.read_dataset``).
5. **train**: link-ar, one epoch (its validation split included), 1 torch thread.
6. **answer**: 10,000 missing-one queries through ``kb.ask_many`` (link-ar).

Then another fresh subprocess does the raw store's work on the same N-Quads (the text the import
writes, from the same file, with its own fresh node IRIs; written before the import, untimed): pyoxigraph ``bulk_load`` and transactional ``load`` into fresh stores, and the same query.
The import is compared to the raw store as a ratio of rates, per wall second and per CPU second.

Time is wall clock and process CPU; memory is the step's peak resident set size of the process
(Linux VmHWM, reset before each step), so it includes what earlier steps keep (the store).

    .venv/bin/python benchmarks/scale.py --sizes 1000,10000          # quick
    .venv/bin/python benchmarks/scale.py --import --sizes 100000,1000000 --out docs/results/scale-import
                                # `linkkb import` as a process, on disk and in memory, beside raw bulk_load
    nice -n 10 .venv/bin/python benchmarks/scale.py                  # 1k .. 1M (long)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

QUERY = """SELECT ?room (COUNT(DISTINCT ?obj) AS ?objects) WHERE {
  GRAPH <urn:linkkb:observed> { ?s lk:dampness <https://w3id.org/linkkb/value/dampness/wet> ;
                                   lk:room ?room ; lk:ofObject ?obj } } GROUP BY ?room"""
PREFIXES = {"lk": "https://w3id.org/linkkb/ontology#"}


# ---- measuring ----------------------------------------------------------------------------------------
def reset_peak() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def peak_bytes() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    return 0


class Step:
    def __init__(self, results: dict, name: str) -> None:
        self.results, self.name = results, name

    def __enter__(self):
        import gc

        gc.collect()
        reset_peak()
        self.t, self.c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        if exc[0] is None:
            self.results[self.name] = {"s": time.perf_counter() - self.t, "cpu": time.process_time() - self.c,
                                       "peak": peak_bytes()}
            print(f"  {self.name}: {self.results[self.name]['s']:.1f} s", file=sys.stderr, flush=True)


# ---- the world, streamed --------------------------------------------------------------------------------
def stream_world(n: int, seed: int = 0):
    """n observations of the household world with proportionally more objects, drawn lazily."""
    import numpy as np

    from linkkb.ontology import Observation
    from linkkb.ontology.generators import household as W

    world = W.HouseholdWorld()
    n_objects = max(1, round(n * W.N_OBJECTS / W.N_INSTANCES))
    n_objects = min(n_objects, n // W.MIN_INSTANCES)
    rng = np.random.default_rng(seed)
    classes = rng.permutation(np.arange(n_objects) % world.nc)
    objects = [world.start_object(rng, int(c)) for c in classes]
    counts = W.MIN_INSTANCES + rng.multinomial(n - W.MIN_INSTANCES * n_objects, np.full(n_objects, 1.0 / n_objects))
    size_edges = world._edges("size", objects, counts)
    for o in objects:
        world.finish_object(rng, o, size_edges)
    edges = world.bin_edges(objects, counts)
    iid = 0
    for oid, (obj, k) in enumerate(zip(objects, counts)):
        bins = {role: W.bin_index(obj.readings[role], edges[role]) for role in W.READING_ROLES}
        for _ in range(k):
            yield Observation.make(world.pairs(obj, world.sample_instance(rng, obj.c), bins), oid, iid)
            iid += 1


#: Validation split of the epoch: at most this many observations (of held-out objects). One process's
#: default (10% of the objects) is 100k observations at 1M, 2M missing-one queries whose logits alone
#: take GiBs, for a score that 2,000 observations give as well.
VALID_MAX = 2000


def is_rank0() -> bool:
    """Whether this process reports: always, except the other ranks under torchrun."""
    return os.environ.get("RANK", "0") == "0"


def one_epoch_config(schema, threads: int = 1, orders: int = 1) -> dict:
    """link-ar for exactly one epoch of the shared step-based loop (``epochs`` caps the epochs; one
    epoch always runs in full), no config search, ``threads`` torch threads. The epoch is one pass
    over the training data, each observation under one random order (``orders`` = 1). The default
    config's epoch is two such passes (``orders_per_epoch`` 2): the loop counts steps, so that only
    sets how often a small world validates; its default 1,000 steps would be an eighth of one pass
    here."""
    return {"epochs": 1, "max_steps": 10**9, "search": {}, "threads": threads, "orders_per_epoch": orders,
            "expert": False}        # the epoch alone (the experts learn from <= 20,000 rows, seconds)


def train_one_epoch(out: dict, data, progress: bool, threads: int = 1, orders: int = 1):
    """Fit link-ar for one epoch on ``data`` minus a validation split of <= VALID_MAX observations;
    under torchrun, data-parallel over the process group (each rank on its shard, as ``linkkb train
    --distributed``)."""
    from linkkb.reasoners import create, distributed

    fraction = min(0.1, VALID_MAX / max(len(data), 1))
    train, valid, _ = data.split(seed=0, fractions=(1.0 - fraction, fraction, 0.0))
    model = create("link-ar", data.schema, **one_epoch_config(data.schema, threads, orders))
    ctx = distributed.init_from_env() if distributed.launched_by_torchrun() else None
    with Step(out, "train 1 epoch"):
        if ctx is None:
            model.fit(train, valid, seed=0, progress=progress)
        else:
            distributed.fit(model, train, valid, seed=0, progress=progress, ctx=ctx)
    if ctx is not None:
        out["processes"] = ctx.world_size
        distributed.shutdown()
    info = getattr(model, "fit_info", {})
    out["train_info"] = {k: v for k, v in info.items() if isinstance(v, (int, float, str))}
    out["train_info"].update(train_rows=len(train), valid_rows=len(valid),
                             ms_per_step=1000 * out["train 1 epoch"]["s"] / max(info.get("steps", 1), 1))
    return model


def run_train_only(n: int, threads: int = 1, orders: int = 1) -> dict:
    """generate (in memory, no files, no store) and one link-ar epoch: the training cost alone."""
    from linkkb.ontology import Dataset, load_schema

    out: dict = {"n": n}
    with Step(out, "generate"):
        data = Dataset.from_observations(load_schema("link"), stream_world(n), name="scale")
    train_one_epoch(out, data, progress=n >= 100_000 and is_rank0(), threads=threads,
                    orders=orders)
    return out


def run_size(n: int, tmp: Path, train_max: int) -> dict:
    import numpy as np

    from linkkb import KnowledgeBase
    from linkkb.facts.dataset import read_dataset
    from linkkb.io.ingest import located, nquads
    from linkkb.ontology import Query
    from linkkb.ontology.jsonl import observation_to_json

    out: dict = {"n": n}
    path = tmp / f"world-{n}.jsonl"
    with Step(out, "generate"):
        with open(path, "w") as f:
            for o in stream_world(n):
                f.write(json.dumps(observation_to_json(o)) + "\n")
    kb = KnowledgeBase("link")
    with open(tmp / f"world-{n}.nq", "w") as f:      # the raw store's input: the text the import writes
        f.writelines(nquads(kb.facts, located([path]), source="scale"))
    with Step(out, "import"):
        added = kb.import_file(path, progress=n >= 100_000)
    assert added == n
    out["triples"] = kb.store.count()
    # the KB's query and pyoxigraph's own call on the same store, interleaved (side by side, one process)
    raw_store = kb.store._store
    times: dict[str, list] = {"query": [], "query raw same store": []}
    for _ in range(5):
        for name, run in (("query", lambda: kb.sparql(QUERY)),
                          ("query raw same store", lambda: list(raw_store.query(QUERY, prefixes=PREFIXES)))):
            t, c = time.perf_counter(), time.process_time()
            rows = run()
            times[name].append((time.perf_counter() - t, time.process_time() - c))
    for name, tc in times.items():
        out[name] = {"s": statistics.median(w for w, _ in tc), "cpu": statistics.median(c for _, c in tc),
                     "rows": len(rows)}
    with Step(out, "read back"):
        data = read_dataset(kb.facts)
    assert len(data) == n
    if n <= train_max:
        model = train_one_epoch(out, data, progress=n >= 100_000)
    else:                       # too long for this machine: answer with a model of 10k rows instead
        out["train 1 epoch"] = {"s": float("nan"), "cpu": float("nan"), "peak": float("nan")}
        model = train_one_epoch({}, data.subset(np.arange(min(10_000, len(data)))), progress=False)
    rng = np.random.default_rng(0)
    queries = []
    names = kb.schema.value_names
    for i in rng.integers(0, len(data), size=10_000):
        row = data.rows[i].tolist()
        hide = row[rng.integers(0, len(row))]
        target = names[hide][0]
        known = [names[g] for g in row if names[g][0] != target]
        queries.append(Query.make(known, target))
    with Step(out, "answer 10k"):
        kb.ask_many(queries, reasoner=model, top_k=5)
    return out


def run_raw(n: int, tmp: Path) -> dict:
    """The raw store's work on the same N-Quads: bulk_load and load into fresh stores, the same query."""
    import pyoxigraph as ox

    path = tmp / f"world-{n}.nq"
    out: dict = {"n": n}
    with Step(out, "bulk_load"):
        store = ox.Store()
        store.bulk_load(path=str(path), format=ox.RdfFormat.N_QUADS)
    times = []
    for _ in range(5):
        t, c = time.perf_counter(), time.process_time()
        list(store.query(QUERY, prefixes=PREFIXES))
        times.append((time.perf_counter() - t, time.process_time() - c))
    out["query"] = {"s": statistics.median(w for w, _ in times), "cpu": statistics.median(c for _, c in times)}
    del store
    with Step(out, "load"):
        store = ox.Store()
        store.load(path=str(path), format=ox.RdfFormat.N_QUADS)
    return out


def sub(mode: str, n: int, tmp: Path, train_max: int, threads: int = 1, nproc: int = 1, orders: int = 1) -> dict:
    case = [__file__, "--case", mode, str(n), str(tmp), "--train-max", str(train_max), "--threads", str(threads),
            "--orders-per-epoch", str(orders)]
    launch = ["-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={nproc}"] if nproc > 1 else []
    r = subprocess.run([sys.executable, *launch, *case], stdout=subprocess.PIPE,
                       env={**os.environ, "OMP_NUM_THREADS": str(threads)})
    if r.returncode != 0:
        raise SystemExit(f"{mode} at {n:,} failed (exit {r.returncode})")
    return json.loads(r.stdout.decode().strip().splitlines()[-1])


def gib(b: int) -> str:
    return f"{b / 2**30:.2f}"


def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1000,10000,100000,1000000")
    ap.add_argument("--train-max", type=int, default=10**9,
                    help="train only at sizes up to this; above, the train row is nan and the 10k answers "
                         "use a model trained on 10k rows")
    ap.add_argument("--train-only", action="store_true",
                    help="only generate (in memory) and train one link-ar epoch at each size: no files, no store")
    ap.add_argument("--threads", type=int, default=1, help="torch threads of the link-ar epoch (default 1)")
    ap.add_argument("--orders-per-epoch", type=int, default=1,
                    help="passes over the data in the epoch, each observation under a new random order "
                         "(default 1; link-ar's own default config has 2)")
    ap.add_argument("--nproc", type=int, default=1,
                    help="--train-only: train data-parallel in this many processes (torchrun, gloo), each "
                         "with --threads threads, as `torchrun -m linkkb train --distributed`")
    ap.add_argument("--import", dest="import_only", action="store_true",
                    help="only `linkkb import` (CLI processes, on disk and in memory) beside raw bulk_load "
                         "(benchmarks/scale_import.py)")
    ap.add_argument("--out", type=Path, default=None, help="--import: write OUT.txt and OUT.json")
    ap.add_argument("--cases", default="disk,raw-disk,memory,raw-memory",
                    help="--import: which cases, of disk, raw-disk, memory, raw-memory")
    ap.add_argument("--case", nargs=3, help=argparse.SUPPRESS)
    return ap.parse_args()


def main() -> None:
    args = parse_args()
    if args.import_only:
        from scale_import import main as import_main

        import_main([int(x) for x in args.sizes.split(",")], args.out, tuple(args.cases.split(",")))
        return
    if args.case:
        mode, n, tmp = args.case
        # import everything now, so a long run is not changed by edits to the checkout meanwhile
        import linkkb.facts.dataset  # noqa: F401
        import linkkb.io.ingest  # noqa: F401
        import linkkb.knowledge_base  # noqa: F401
        import linkkb.reasoners.link_ar  # noqa: F401
        from linkkb.ontology import load_schema

        one_epoch_config(load_schema("link"))
        res = (run_size(int(n), Path(tmp), args.train_max) if mode == "kb" else
               run_train_only(int(n), args.threads, args.orders_per_epoch) if mode == "train" else run_raw(int(n), Path(tmp)))
        if is_rank0():
            print(json.dumps(res), flush=True)
        return
    from linkkb.ontology.text import table

    load = os.getloadavg()[0]
    if args.train_only:
        rows = []
        for n in [int(x) for x in args.sizes.split(",")]:
            print(f"{n:,} observations (train only)", file=sys.stderr)
            r = sub("train", n, Path(tempfile.gettempdir()), args.train_max, args.threads, args.nproc,
                    args.orders_per_epoch)
            print(json.dumps(r), file=sys.stderr, flush=True)
            t, info = r["train 1 epoch"], r["train_info"]
            rows.append([f"{n:,}", f"{info['train_rows']:,}", f"{info['steps']:,}", f"{t['s']:.1f}", f"{t['cpu']:.1f}",
                         f"{info['ms_per_step']:.1f}", gib(t["peak"]), f"{r['generate']['s']:.1f}"])
        print(f"benchmarks/scale.py --train-only: {os.cpu_count()} CPUs, load average at start {load:.1f} "
              f"(shared machine), now {os.getloadavg()[0]:.1f}; link-ar one epoch, {args.nproc} process(es) "
              f"x {args.threads} torch thread(s), {args.orders_per_epoch} order(s) per observation")
        print(table(rows, ["observations", "train rows", "steps", "epoch wall s", "cpu s", "ms/step",
                           "peak RSS GiB", "generate s"]))
        return
    rows, summary = [], []
    for n in [int(x) for x in args.sizes.split(",")]:
        with tempfile.TemporaryDirectory(prefix="linkkb-scale-") as tmp:
            print(f"{n:,} observations", file=sys.stderr)
            kb = sub("kb", n, Path(tmp), args.train_max)
            raw = sub("raw", n, Path(tmp), args.train_max)
            print(json.dumps({"kb": kb, "raw": raw}), file=sys.stderr, flush=True)   # nothing lost if a later size fails
        for step in ("generate", "import", "read back", "train 1 epoch", "answer 10k"):
            r = kb[step]
            rows.append([f"{n:,}", step, f"{r['s']:.2f}", f"{r['cpu']:.2f}", gib(r["peak"])])
        for step in ("bulk_load", "load"):
            r = raw[step]
            rows.append([f"{n:,}", f"raw pyoxigraph {step}", f"{r['s']:.2f}", f"{r['cpu']:.2f}", gib(r["peak"])])
        imp, bl = kb["import"], raw["bulk_load"]
        summary.append([f"{n:,}", f"{kb['triples']:,}", f"{n / imp['s']:,.0f}", f"{n / bl['s']:,.0f}",
                        f"{bl['s'] / imp['s']:.2f}", f"{bl['cpu'] / imp['cpu']:.2f}",
                        f"{raw['load']['s'] / imp['s']:.2f}",
                        f"{kb['query']['s']:.3f}", f"{raw['query']['s']:.3f}",
                        f"{kb['query']['s'] / raw['query']['s']:.2f}",
                        f"{kb['query']['s'] / kb['query raw same store']['s']:.2f}",
                        f"{kb['query']['cpu'] / kb['query raw same store']['cpu']:.2f}"])
    print(f"benchmarks/scale.py: {os.cpu_count()} CPUs, load average at start {load:.1f} (shared machine), "
          "1 torch thread")
    print(table(rows, ["observations", "step", "wall s", "cpu s", "peak RSS GiB"]))
    print()
    print(table(summary, ["observations", "triples", "import obs/s", "bulk_load obs/s", "import/bulk_load (wall)",
                          "(cpu)", "import/load (wall)", "wet-room query s", "raw query s (bulk_load store)",
                          "query ratio", "ratio to raw call on the KB's store (wall)", "(cpu)"]))


if __name__ == "__main__":
    main()
