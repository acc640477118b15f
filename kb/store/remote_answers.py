"""Reading a remote SPARQL endpoint's answers without trusting them.

A remote store is another program, possibly broken, misconfigured or hostile: a proxy's HTML login
page with status 200, an answer with other variables than asked, a result that never ends, a body
cut short. Everything it sends goes through here, so that each of these ends as one
:class:`~linkkb.store.base.StoreError` naming the endpoint, and memory stays bounded whatever it sends:

- a query answer is read into memory only up to ``max_bytes`` and parsed only up to ``max_rows``
  rows, and must be complete by its deadline (the store's ``timeout``);
- a streamed graph read is parsed as it arrives, stops past its own, larger cap
  (``max_graph_bytes``) and must be complete by its deadline too;
- the answer's media type decides the parser (SPARQL results JSON / XML / TSV, or an RDF format);
  anything else is refused with the start of what came;
- the KB's own queries read rows through :class:`RemoteResult`, so an answer without the variable
  the query selects, or without the row it must have (``COUNT`` always has one), is reported as
  the store's fault instead of failing later as a ``KeyError`` or ``IndexError``.
"""

from __future__ import annotations

import io
import time
from typing import Any, Iterable, Sequence

from linkkb.store.base import SelectResult, StoreError, terms_of_answer

#: Media types of SELECT / ASK answers -> pyoxigraph QueryResultsFormat attribute.
RESULT_TYPES = {"application/sparql-results+json": "JSON", "application/json": "JSON",
                "application/sparql-results+xml": "XML", "text/tab-separated-values": "TSV"}
#: Media types of CONSTRUCT / DESCRIBE answers -> pyoxigraph RdfFormat attribute.
GRAPH_TYPES = {"application/n-triples": "N_TRIPLES", "text/plain": "N_TRIPLES", "text/turtle": "TURTLE",
               "application/n-quads": "N_QUADS", "application/trig": "TRIG", "application/rdf+xml": "RDF_XML"}


def media_type(response: Any) -> str:
    return response.headers.get("content-type", "").split(";")[0].strip().lower()


def snippet(data: bytes) -> str:
    """The start of a body, on one line, for an error message."""
    text = " ".join(data[:400].decode("utf-8", "replace").split())
    return (text[:200] + "...") if len(text) > 200 else (text or "(empty body)")


def read_capped(response: Any, url: str, max_bytes: int, deadline: float | None) -> bytes:
    """The whole body of a streamed response, refused past ``max_bytes`` or past ``deadline``
    (a ``time.monotonic()`` value). Transport errors while reading propagate (the caller retries)."""
    parts, size = [], 0
    try:
        for part in response.iter_bytes(1 << 16):
            size += len(part)
            if size > max_bytes:
                raise StoreError(f"the SPARQL store at {url} sent more than {_mb(max_bytes)} for one answer; "
                                 "narrow the query (LIMIT) or raise the store's max_bytes")
            if deadline is not None and time.monotonic() > deadline:
                raise StoreError(f"the SPARQL store at {url} did not finish its answer in time "
                                 f"({size:,} bytes so far); raise the store's timeout (--endpoint-timeout)")
            parts.append(part)
    finally:
        response.close()
    return b"".join(parts)


def parse_answer(data: bytes, ctype: str, url: str, max_rows: int) -> "SelectResult | bool | list":
    """A query answer parsed by the parser its media type names; rows past ``max_rows`` refused."""
    import pyoxigraph as ox

    if ctype in RESULT_TYPES:
        fmt = RESULT_TYPES[ctype]
        try:
            answer = ox.parse_query_results(data, format=getattr(ox.QueryResultsFormat, fmt))
            if isinstance(answer, ox.QuerySolutions):
                names = [v.value for v in answer.variables]
                return RemoteResult(url, names, _bounded(({n: s[n] for n in names} for s in answer), url, max_rows))
            return terms_of_answer(answer)
        except SyntaxError as e:
            raise StoreError(f"the SPARQL store at {url} sent an invalid SPARQL {fmt} answer: {e}") from None
    if ctype in GRAPH_TYPES:
        fmt = GRAPH_TYPES[ctype]
        try:
            triples = list(_bounded(ox.parse(data, format=getattr(ox.RdfFormat, fmt)), url, max_rows))
        except SyntaxError as e:
            raise StoreError(f"the SPARQL store at {url} sent invalid {fmt.replace('_', '-')}: {e}") from None
        return [ox.Triple(q.subject, q.predicate, q.object) for q in triples]
    raise StoreError(f"the SPARQL store at {url} answered with {ctype or 'no media type'}, not SPARQL results "
                     f"or RDF (is it a SPARQL endpoint?): {snippet(data)}")


def _bounded(rows: Iterable, url: str, max_rows: int):
    for i, row in enumerate(rows):
        if i >= max_rows:
            raise StoreError(f"the SPARQL store at {url} sent more than {max_rows:,} rows for one answer; "
                             "narrow the query (LIMIT) or raise the store's max_rows")
        yield row


class RemoteRow(dict):
    """One row of a remote answer: a variable the answer does not have is the store's fault."""

    __slots__ = ("url",)

    def __missing__(self, name: str):
        raise StoreError(f"the SPARQL store at {self.url} answered without the variable ?{name} "
                         f"(its answer has {', '.join('?' + k for k in self) or 'no variable'}); "
                         "is it a SPARQL 1.1 endpoint?")


class RemoteResult(SelectResult):
    """The rows of a remote SELECT answer (see :class:`RemoteRow`); a row asked for past the end is
    the store's fault too (the KB only indexes rows an answer must have)."""

    def __init__(self, url: str, variables: Sequence[str], rows: Iterable[dict]) -> None:
        self.url = url
        super().__init__(variables, (self._row(r) for r in rows))

    def _row(self, values: dict) -> RemoteRow:
        row = RemoteRow(values)
        row.url = self.url
        return row

    def __getitem__(self, index):  # type: ignore[override]
        try:
            return super().__getitem__(index)
        except IndexError:
            raise StoreError(f"the SPARQL store at {self.url} answered {len(self)} rows where the query "
                             "always has one (an aggregate); is it a SPARQL 1.1 endpoint?") from None


class BoundedReader(io.RawIOBase):
    """A file-like view of a streamed HTTP body, so big graphs parse as they arrive; past
    ``max_bytes``, past ``deadline`` (``time.monotonic()``) or on a broken connection it raises
    :class:`StoreError` naming ``url``."""

    def __init__(self, response: Any, url: str, max_bytes: int, deadline: float) -> None:
        import httpx

        self._it = response.iter_bytes(1 << 20)
        self._buf, self._off, self._size = b"", 0, 0
        self._url, self._max, self._deadline, self._errors = url, max_bytes, deadline, httpx.HTTPError

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:  # type: ignore[override]
        while self._off >= len(self._buf):
            try:
                self._buf = next(self._it, None)
            except self._errors as e:
                raise StoreError(f"the SPARQL store at {self._url} broke off its answer: "
                                 f"{type(e).__name__}: {e}") from None
            self._off = 0
            if self._buf is None:
                self._buf = b""
                return 0
            self._size += len(self._buf)
            if self._size > self._max:
                raise StoreError(f"the SPARQL store at {self._url} sent more than {_mb(self._max)} for one "
                                 "graph; raise the store's max_graph_bytes if the KB is that big")
            if time.monotonic() > self._deadline:
                raise StoreError(f"the SPARQL store at {self._url} did not finish sending a graph in time "
                                 f"({self._size:,} bytes so far); raise the store's timeout (--endpoint-timeout)")
        n = min(len(b), len(self._buf) - self._off)
        b[:n] = memoryview(self._buf)[self._off:self._off + n]
        self._off += n
        return n


def _mb(n: int) -> str:
    return f"{n / (1 << 20):g} MiB"
