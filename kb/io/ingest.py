"""The one way observations get into a KB: ``linkkb import``, ``KnowledgeBase.import_file`` and
``observe``, ``POST /observations`` and ``benchmarks/scale.py`` all call :func:`ingest`.

It streams: each observation is read (JSON Lines files one line at a time, :func:`located`), validated
against the schema (synonyms resolved; a bad one raises naming ``file:line`` and the nearest valid
names), given its node IRI, checked against the KB in chunks, encoded as N-Quads and handed to the
store while the store reads, so memory stays flat however many there are. Nothing is visible before
the last observation is validated and written, by one of two writers:

- **staged** (an Oxigraph store on disk, the KB folder): Oxigraph's bulk loader fills a hard-linked
  copy of the store, which then replaces it by one journaled swap (:mod:`linkkb.store.staging`). A bad row,
  Ctrl-C, SIGTERM or kill -9 before the swap leave the store untouched; the next open removes the copy.
- **transaction** (everything else: small writes, in-memory and remote stores): one store transaction
  (``Store.add_nquads``). An empty in-memory Oxigraph store is bulk-loaded into a fresh store and
  swapped in, for the same speed.

Idempotence, by one rule: an observation is known by its node IRI. With ``skip_held`` (imports)
observations the KB already holds are skipped and counted; without it (``observe``) they are refused.
With ``content_iris`` an observation without an IRI gets one made from its content (object id,
instance id, time as given, canonical pairs, and how many identical ones came before it in the same
import), so importing a file twice adds it once.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import sys
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

from linkkb.ontology import DataFormatError, Observation
from linkkb.ontology import namespaces as ns

from linkkb.store.folder import meta_of
from linkkb.store.interrupts import Cancelled, deferred
from linkkb.facts.rdf import Run, check_iri, new_iri, normalise_time, observation_placement, run_iri
from linkkb.facts.core import Facts
from linkkb.facts.reading import count_observations
from linkkb.facts.writing import ImportResult, delete_nodes, exists_any, held as held_iris

#: Observations validated, then checked against the KB together (one query per chunk).
CHUNK = 5000
#: Writes of at least this many observations to an on-disk Oxigraph store are staged.
STAGE_MIN = 5000
#: Observations of the first bulk_load call of a staged write, and of each later one (~2.5M and
#: ~1.2M quads of the household world). Oxigraph's bulk loader is fastest in one call (it builds
#: batches side by side) but holds a call's batches in memory, and each further call's files are
#: compacted with the earlier ones: so an import of up to 100k observations is one call (0.78x raw
#: bulk_load, peak 1.5 GiB) and a larger one goes on in calls of 50k, which bound the peak (1M:
#: 1.4 GiB, where calls of 100k peaked at 1.8). Measured in experiments/import_pieces_dev.py.
FIRST_PIECES, BULK_PIECES = 100_000, 50_000

Located = tuple[str, Observation]


@dataclass
class Ingested:
    """What :func:`ingest` did: observations ``added`` and ``skipped`` (already in the KB), the node
    IRIs written when asked for (``nodes``), and which writer wrote them."""

    added: int = 0
    skipped: int = 0
    nodes: list[str] = field(default_factory=list)
    writer: str = ""
    announce: Callable[[], None] | None = None
    rows: list | None = None        # (object id, time, value ids) of each one added, when asked for


def jsonl_records(paths: Sequence[str | Path]) -> int | None:
    """About the number of non-blank lines of JSON Lines files (the import bar's total), counted in
    bytes; None when a file is of another format or cannot be read (its error comes later)."""
    n = 0
    for path in map(Path, paths):
        if path.suffix.lower() != ".jsonl":
            return None
        try:
            with path.open("rb") as f:
                last = b"\n"
                for block in iter(lambda: f.read(1 << 20), b""):
                    n += block.count(b"\n") - block.count(b"\n\n") - block.count(b"\n\r\n")
                    last = block[-1:]
                n += last != b"\n"
        except OSError:
            return None
    return n


def located(paths: Sequence[str | Path], schema=None) -> Iterator[Located]:
    """(where, observation) for every observation of data files, in order. JSON Lines files are
    streamed (``where`` is ``file:line``); other formats are read whole (``file: observation N``)."""
    from linkkb.ontology.jsonl import parse_line

    from linkkb.io.sources import read_file

    for path in map(Path, paths):
        if path.suffix.lower() != ".jsonl":
            for i, o in enumerate(read_file(path, schema), 1):
                yield f"{path}: observation {i}", o
            continue
        if not path.exists() or path.is_dir():
            read_file(path)                     # its clear error (no such file, a directory)
        with path.open(encoding="utf-8") as f:
            n = 0
            try:
                for n, line in enumerate(f, 1):
                    if line.strip():
                        try:
                            o = parse_line(line)
                        except ValueError as e:
                            raise DataFormatError(f"{path}:{n}: malformed observation: {e}") from None
                        yield f"{path}:{n}", o
            except UnicodeDecodeError:
                raise DataFormatError(f"{path}:{n + 1}: not UTF-8 text (is it a JSON Lines file?)") from None


def numbered(observations: Iterable[Observation]) -> Iterator[Located]:
    """(where, observation) for observations given in Python: ``observation N (object X)``."""
    for i, o in enumerate(observations, 1):
        yield f"observation {i}" + (f" (object {o.object_id})" if o.object_id is not None else ""), o


class ContentIRIs:
    """Node IRIs made from observations' content (see the module doc); holds one short digest and a
    count per distinct content, not the content."""

    def __init__(self) -> None:
        self._seen: dict[bytes, int] = {}

    def iri(self, o: Observation, pairs: list[tuple[str, str]]) -> str:
        key = json.dumps([o.object_id, o.instance_id, o.time, sorted(pairs)])
        short = hashlib.blake2b(key.encode(), digest_size=16).digest()
        k = self._seen[short] = self._seen.get(short, 0) + 1
        return ns.OBS_PREFIX + hashlib.sha256(f"{key}#{k}".encode()).hexdigest()[:32]


def ingest(facts: Facts, items: Iterable[Located], source: str | None = None, *, skip_held: bool = False,
           content_iris: bool = False, extra_lines: Sequence[str] = (), keep_nodes: bool = False,
           total: int | None = None, progress: bool = False, report=None, bar_total: int | None = None,
           rows: bool = False) -> Ingested:
    """Validate, encode and write observations (see the module doc); all or nothing. ``source``
    names the run of those without their own; ``total`` (when known) picks the writer and sizes
    the progress bar (else ``bar_total``, an estimate for the bar only); ``report`` (a callable
    taking a string) is told when writing starts."""
    facts.check_writable()
    result = Ingested(rows=[] if rows else None)
    staged = facts.store.capabilities.bulk_load and facts.store.path is not None and (total is None or total >= STAGE_MIN)
    it = iter(items)
    if progress:        # shown after 2 s: a quick error stays the only line
        from tqdm import tqdm

        it = iter(tqdm(it, total=total if total is not None else bar_total, desc="import", unit="obs", file=sys.stderr, leave=False, mininterval=1,
                       delay=2))
    if report is not None:              # once the first chunk is valid, as the store starts to read
        what = (f"{total} observations" if total is not None else "the observations")
        result.announce = lambda: report(f"writing {what} " + ("(staged, swapped in at the end) ..." if staged
                                                                 else "in one transaction ..."))
    fresh = facts.store.capabilities.bulk_load and facts.store.path is None and len(facts.store) == 0
    result.writer = "staged" if staged else "fresh" if fresh else "transaction"
    nodes: list[str] | None = [] if keep_nodes or result.writer == "transaction" else None
    new_runs: list[str] = []
    from linkkb.facts.counts import Tally

    tally = Tally.start(facts) if facts.path is not None else None
    text = _blocks(facts, it, source, skip_held, content_iris, extra_lines, result, nodes, new_runs, tally)
    if facts.store.capabilities.bulk_load:     # the store parses with the GIL released
        from linkkb.io.prefetch import prefetched

        text = prefetched(text)     # Python makes the next N-Quads while the store parses (no GIL)
    try:
        if staged:
            _write_staged(facts, text, result)
        elif fresh:
            _write_fresh(facts, text)
        else:
            _write_transaction(facts, text, nodes if nodes is not None else [], new_runs)
    finally:
        getattr(text, "close", lambda: None)()      # a failed or cancelled write stops the helper now
    if tally is not None:
        tally.finish()
    if nodes is not None and keep_nodes:
        result.nodes = nodes
    return result


def import_files(facts: Facts, paths, schema=None, progress: bool = False, report=None) -> ImportResult:
    """:meth:`KnowledgeBase.import_file`: the files' observations through :func:`ingest`, skipping
    those the KB holds (content IRIs). ``schema="infer"`` reads the files whole to infer it."""
    from linkkb.ontology import SchemaError, load_schema

    from linkkb.io.sources import load_observations

    facts.check_writable()
    paths = [paths] if isinstance(paths, (str, Path)) else list(paths)
    if not paths:
        raise DataFormatError("no files to import")
    observations = None
    if schema is not None and str(schema) == "infer":
        if count_observations(facts) > 0:
            raise SchemaError(f"this KB already holds observations under schema {facts.schema.name!r}; "
                              "--schema infer only applies to a new KB")
        sch, observations = load_observations(paths, "infer", report)
        facts.adopt_schema(sch)
        items = numbered(observations)
    else:
        if schema is not None and load_schema(schema) != facts.schema:
            raise SchemaError(f"this KB uses schema {facts.schema.name!r}, not {load_schema(schema).name!r}")
        items = located(paths, facts.schema)
    if not facts.name:
        facts.name = ",".join(Path(p).stem for p in paths)
    before = facts.data_version if facts.path is None or count_observations(facts) else ""    # "": an empty KB
    total = len(observations) if observations is not None else None
    done = ingest(facts, items, f"import-{uuid.uuid4().hex[:12]}", skip_held=True, content_iris=True, total=total,
                  progress=progress, report=report, bar_total=jsonl_records(paths) if progress and total is None else None,
                  rows=facts.path is not None)
    if facts.path is not None:
        facts.write_meta()
        from linkkb.facts.observed import fold_into_folder

        fold_into_folder(facts, before, done.rows or [])          # object memory's arrays, without a re-read
    return ImportResult(done.added, done.skipped)


def nquads(facts, items: Iterable[Located], source: str | None = None, content_iris: bool = True) -> Iterator[str]:
    """The N-Quads text that importing ``items`` into ``kb`` would write (validated; nothing is
    written): the input of the raw-store comparisons in ``benchmarks/``."""
    return _blocks(facts, iter(items), source, True, content_iris, (), Ingested(), None, [])


def _chunks(it: Iterator[Located], size: int) -> Iterator[list[Located]]:
    while True:
        block = list(itertools.islice(it, size))
        if not block:
            return
        yield block


def _validated(facts, chunk: list[Located], seen: set[str], content: ContentIRIs | None
               ) -> list[tuple[Observation, list[int]]]:
    """(observation with its IRI, value ids) of a chunk; raises naming the first bad one."""
    out = []
    names = facts.schema.value_names.__getitem__
    for where, o in chunk:
        ids = facts.encode(o, where)         # unknown names raise, naming ``where`` and the nearest ones
        try:
            normalise_time(o.time)
        except DataFormatError as e:
            raise DataFormatError(f"{where}: {e}") from None
        if o.iri:
            try:
                check_iri(o.iri)
            except DataFormatError as e:
                raise DataFormatError(f"{where}: {e}") from None
            if o.iri in seen:
                raise DataFormatError(f"{where}: the observation IRI <{o.iri}> appears twice in one import")
            seen.add(o.iri)
        elif content is not None:
            o = replace(o, iri=content.iri(o, [names(g) for g in ids]))
        out.append((o, ids))
    return out


def _blocks(facts, it: Iterator[Located], source: str | None, skip_held: bool, content_iris: bool,
            extra_lines: Sequence[str], result: Ingested, nodes: list[str] | None,
            new_runs: list[str], tally=None) -> Iterator[str]:
    """The N-Quads text of the observations, one block per observation, then their run nodes
    (told to ``tally``, a :class:`linkkb.facts.counts.Tally`, when given)."""
    batch_run = Run(run_iri(source) if source else new_iri(ns.RUN_PREFIX + "observe-"), label=source or "observe")
    runs: dict[str, Run] = {}
    encode = facts.encoder.observation
    seen: set[str] = set()
    content = ContentIRIs() if content_iris else None
    used_batch = False
    for chunk in _chunks(it, CHUNK):
        placed = _validated(facts, chunk, seen, content)
        held = held_iris(facts.store, [o.iri for o, _ in placed if o.iri])
        if result.announce is not None:
            result.announce()
            result.announce = None
        if held and not skip_held:
            raise DataFormatError(f"observations already in the KB: {', '.join(sorted(held)[:3])}")
        if tally is not None:
            tally.chunk([observation_placement(o, runs, batch_run)[1] for o, _ in placed if o.iri not in held])
        for o, ids in placed:
            if o.iri in held:
                result.skipped += 1
                continue
            node, obj, run, at = observation_placement(o, runs, batch_run)
            used_batch = used_batch or run is batch_run
            if nodes is not None:
                nodes.append(node)
            result.added += 1
            if result.rows is not None:
                result.rows.append((str(obj), at, ids))
            block = encode(node, ids, obj, o.instance_id, at, run.iri, o.extra)
            if tally is not None:
                tally.observation(obj, ids, block)
            yield block
    if not result.added:
        return
    for run in ([batch_run] if used_batch else []) + list(runs.values()):
        new = (run is batch_run and not source) or not exists_any(facts.store, run.iri)
        if new:
            new_runs.append(run.iri)
        for line in run.lines(ns.OBSERVED_GRAPH):
            if new and tally is not None:
                tally.written(line)
            yield line
    if extra_lines and tally is not None:
        tally.valid = False                 # lines of another kind: count them again later
    yield from extra_lines


def _write_staged(facts, text: Iterator[str], result: Ingested) -> None:
    """Bulk-load a copy of the on-disk store, then swap it in (:class:`linkkb.store.staging.Staging`)."""
    from linkkb.store.staging import Staging

    staging = Staging(facts.path, facts.store.path.name)
    staged = None
    with deferred() as window:
        try:
            staged = staging.open(facts.store)
            size = FIRST_PIECES
            while staged.bulk_load(itertools.islice(text, size), check=window.check) == size:
                size = BULK_PIECES          # one bulk_load per block: its memory is that of one block
            window.check()
            if not result.added:            # every observation was skipped: nothing to swap in
                staging.abort(staged)
                return
            meta = meta_of(facts.name, facts.store, uuid.uuid4().hex, facts.schema)
            staging.commit(staged, facts.store, meta)
        except BaseException:
            staging.abort(staged)
            raise
        facts.data_version = meta["data_version"]
        facts.writes += 1              # inside the window: a signal after this is after the commit


@contextmanager
def staged_write(facts) -> Iterator[None]:
    """Inside, ``kb.store`` is a hard-linked copy of the KB folder's store; on leaving, the copy is
    swapped in as one commit (kill -9, an error, Ctrl-C or SIGTERM before it: the store is as it
    was). For writes of several transactions (``infer``: its predictions, then the removal of those
    they replace). Stores other than an on-disk Oxigraph write in place."""
    if not facts.store.capabilities.bulk_load or facts.store.path is None or facts.path is None:
        yield
        return
    from linkkb.store.staging import Staging

    live = facts.store
    staging = Staging(facts.path, live.path.name)
    staged = None
    with deferred() as window:
        try:
            staged = facts.store = staging.open(live)
            yield
            window.check()
            facts.store = live
            staging.commit(staged, live, meta_of(facts.name, live, facts.data_version, facts.schema))
        except BaseException:
            facts.store = live
            staging.abort(staged)
            raise


def _write_fresh(facts, text: Iterator[str]) -> None:
    """An empty in-memory store: bulk-load a fresh one, which replaces it at the end."""
    from linkkb.store.oxigraph_store import OxigraphStore

    fresh = OxigraphStore()
    with deferred() as window:
        fresh.bulk_load(text, check=window.check)
        window.check()
        facts.mark_data_changed()
        facts.store = fresh            # the empty store it replaces held nothing
        facts.writes += 1


def _write_transaction(facts, text: Iterator[str], nodes: list[str], new_runs: list[str]) -> None:
    """One store transaction, undone under SIGINT / SIGTERM that arrive while it commits."""
    facts.mark_data_changed()
    with deferred() as window:
        facts.store.add_nquads(text, check=window.check)
        if window.arrived() is not None:
            delete_nodes(facts.store, nodes + new_runs)
            raise Cancelled(window.signum)
        facts.writes += 1
