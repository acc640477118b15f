"""SPARQL answers written as they are evaluated: what ``/sparql`` streams.

:func:`lazy_query` runs the checks of :func:`linkkb.sparql.guard.check` and returns the engine's own
answer (pyoxigraph's ``QuerySolutions``, ``QueryBoolean`` or ``QueryTriples``), which evaluates rows
only as they are read; :func:`write_answer` hands it to pyoxigraph's writers with a file-like
``output``, so the first rows reach the client while later ones are still being found, and memory
stays flat whatever the answer's size. Such an answer must be read in the thread that made it.

:func:`finishes_before_first_row` tells the queries whose first row needs all of the engine's work
(aggregates, ``GROUP BY``, ``ORDER BY``, ``HAVING``, ``MINUS``, ``EXISTS``, ``ASK``): a reader that
stops between rows cannot stop those, so the service runs them where they can be stopped.
"""

from __future__ import annotations

import re
from functools import lru_cache
from typing import TYPE_CHECKING, IO, Any, Sequence

from linkkb.ontology import QueryError
from linkkb.sparql.guard import check, keywords
from linkkb.sparql.results import GRAPH_FORMATS, RESULT_FORMATS, prefixes

if TYPE_CHECKING:
    from linkkb.facts.core import Facts

#: Keywords of a query whose engine work all happens before its first row.
BLOCKING = frozenset({"COUNT", "SUM", "AVG", "MIN", "MAX", "SAMPLE", "GROUP_CONCAT", "GROUP", "ORDER",
                      "HAVING", "MINUS", "EXISTS", "ASK"})


#: The most rows a query answered where it arrives may ask for (see :func:`bounded_scan`).
SCAN_LIMIT = 1000
_PLACEHOLDERS = re.compile(r'"""(?:[^"\\]|\\.|"(?!""))*"""|\'\'\'(?:[^\'\\]|\\.|\'(?!\'\'))*\'\'\''
                           r'|"(?:[^"\\\n]|\\.)*"|\'(?:[^\'\\\n]|\\.)*\'|<[^<>"{}|^`\\\s]*>|#[^\n]*')
_NAME = r"[A-Za-z][\w\-.]*"
_TERM = (rf"(?:[?$]\w+|<>|(?:{_NAME})?:[\w\-.]*|\"\"(?:@[A-Za-z][\w\-]*|\^\^(?:<>|(?:{_NAME})?:[\w\-.]*))?"
         r"|[+-]?\d+(?:\.\d+)?|a)")
_SCAN = re.compile(rf"\s*(?:(?:PREFIX\s+(?:{_NAME})?:\s*<>|BASE\s*<>)\s*)*SELECT\s+(?:\*|(?:[?$]\w+\s*)+)\s*"
                   rf"(?:WHERE\s*)?{{\s*{_TERM}\s+{_TERM}\s+{_TERM}\s*\.?\s*}}\s*LIMIT\s+(\d+)\s*", re.IGNORECASE)


def finishes_before_first_row(query: str) -> bool:
    """Whether ``query`` (probably) does all its work before its first row (see the module doc)."""
    return any(w in BLOCKING for w in keywords(query))


@lru_cache(maxsize=1024)
def bounded_scan(query: str) -> bool:
    """Whether ``query`` is a SELECT of one triple pattern with ``LIMIT`` at most :data:`SCAN_LIMIT`
    (no FILTER, DISTINCT, ORDER BY, OFFSET, path or second pattern): the engine answers it with one
    index scan that stops at the limit, each match a row, so its work is bounded by the limit and it
    can be answered where it arrives, without a hand-over to a worker thread."""
    text = _PLACEHOLDERS.sub(lambda m: '""' if m.group(0)[0] in "\"'" else "<>" if m.group(0)[0] == "<" else " ", query)
    match = _SCAN.fullmatch(text)
    return match is not None and int(match.group(1)) <= SCAN_LIMIT


def lazy_query(facts: "Facts", query: str, default_graph: Sequence[str] | None = None,
               named_graphs: Sequence[str] | None = None, base_iri: str | None = None) -> Any:
    """The engine's lazy answer to a read-only ``query`` on the facts' store (None when the store
    cannot give one: read it with ``kb.sparql`` then). Raises :class:`QueryError` for a refused or invalid query."""
    if not facts.store.capabilities.lazy_answers:
        return None
    check(query)
    try:
        return facts.store.lazy_answer(query, default_graph=default_graph, named_graphs=named_graphs,
                                       base_iri=base_iri)
    except OSError as e:
        raise QueryError(f"the query failed: {e}") from None


def is_graph(answer: Any) -> bool:
    """Whether a lazy answer is a graph (CONSTRUCT / DESCRIBE) rather than solutions or a boolean."""
    import pyoxigraph as ox

    return isinstance(answer, ox.QueryTriples)


def format_names(answer: Any) -> dict[str, str]:
    """The formats a lazy answer can be written in: short name -> media type."""
    import pyoxigraph as ox

    if is_graph(answer):
        return {k: getattr(ox.RdfFormat, a).media_type for k, a in GRAPH_FORMATS.items()}
    return {k: getattr(ox.QueryResultsFormat, a).media_type for k, a in RESULT_FORMATS.items()}


def write_answer(answer: Any, fmt: str, output: IO[bytes]) -> None:
    """Write a lazy answer in format ``fmt`` (a key of :func:`format_names`) to ``output`` as the
    engine produces it; an exception raised by ``output.write`` stops the evaluation."""
    import pyoxigraph as ox

    if not is_graph(answer):
        answer.serialize(output, getattr(ox.QueryResultsFormat, RESULT_FORMATS[fmt]))
        return
    rformat = getattr(ox.RdfFormat, GRAPH_FORMATS[fmt])
    triples: Any = answer
    if rformat.supports_datasets:
        default = ox.DefaultGraph()
        triples = (ox.Quad(t.subject, t.predicate, t.object, default) for t in answer)
    kw = {"prefixes": prefixes()} if fmt in ("ttl", "trig") else {}
    ox.serialize(triples, output, rformat, **kw)
