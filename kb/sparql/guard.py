"""Read-only SPARQL with a time limit: what ``kb.sparql`` and ``linkkb sparql`` run.

- **Updates are refused by name** (``INSERT``, ``DELETE``, ``LOAD``, ``CLEAR``, ...): the query
  interface only reads; the KB changes through import, observe and retract.
- **No network unless asked**: a ``SERVICE`` clause would make the store call another endpoint
  over HTTP from a read command; it is refused unless ``allow_service=True`` (``--allow-service``).
- **A time limit, and Ctrl-C**: Oxigraph cannot cancel a running query, so the query runs in a
  worker thread (Oxigraph releases the GIL while it evaluates) and the caller waits for it with a
  deadline, interruptible by Ctrl-C. On timeout or Ctrl-C the caller gets control back at once;
  the abandoned query finishes (or the process exits) in the background.

The keyword checks look at the query with its comments, strings and IRIs blanked out, so a literal
``"INSERT"`` or an IRI ``<http://ex/service>`` is no reason to refuse.
"""

from __future__ import annotations

import re
import threading
from typing import Any, Callable, Sequence

from linkkb.ontology import QueryError

DEFAULT_TIMEOUT = 30.0

UPDATE_WORDS = ("INSERT", "DELETE", "LOAD", "CLEAR", "CREATE", "DROP", "COPY", "MOVE", "ADD", "WITH")

_BLANK = re.compile(r'"""(?:[^"\\]|\\.|"(?!""))*"""|\'\'\'(?:[^\'\\]|\\.|\'(?!\'\'))*\'\'\''
                    r'|"(?:[^"\\\n]|\\.)*"|\'(?:[^\'\\\n]|\\.)*\'|<[^<>"{}|^`\\\s]*>|#[^\n]*')


def blanked(text: str) -> str:
    """``text`` with its strings, IRIs and comments replaced by spaces of the same length, so the
    positions of its keywords and braces are those of the original."""
    return _BLANK.sub(lambda m: " " * len(m.group(0)), text)


def _keywords(query: str) -> list[str]:
    """Bare words of the query (not in strings, IRIs, comments; not variables or prefixed names)."""
    text = blanked(query)
    return [m.group(1).upper() for m in re.finditer(r"(?<![\w?$:.\-])([A-Za-z]+)(?![\w:\-])", text)]


def check(query: str, allow_service: bool = False) -> None:
    """Raise :class:`QueryError` for an update, or a SERVICE call that was not allowed."""
    if not isinstance(query, str) or not query.strip():
        raise QueryError("empty SPARQL query")
    words = _keywords(query)
    update = next((w for w in words if w in UPDATE_WORDS), None)
    if update is not None:
        raise QueryError(f"updates are not allowed here ({update}): SPARQL through linkkb only reads; "
                         "change the KB with 'linkkb import' (or observe / retract in Python)")
    if "SERVICE" in words and not allow_service:
        raise QueryError("the query calls another endpoint (SERVICE) over the network; linkkb does not do "
                         "that unless asked: add --allow-service (kb.sparql(..., allow_service=True))")


def check_update(update: str, allow_network: bool = False) -> None:
    """Raise :class:`QueryError` for an empty update, or one that reaches the network (``LOAD``,
    ``SERVICE``) when ``allow_network`` is False. What the update may change is checked by
    ``KnowledgeBase.update`` on a staged copy."""
    if not isinstance(update, str) or not update.strip():
        raise QueryError("empty SPARQL update")
    words = set(_keywords(update))
    reach = sorted(words & {"LOAD", "SERVICE"})
    if reach and not allow_network:
        raise QueryError(f"the update reaches the network ({', '.join(reach)}); linkkb does not do that unless "
                         "asked: kb.update(..., allow_network=True), 'linkkb sparql --update --allow-network'")
    if "RAND" in words:
        raise QueryError("the update uses RAND(): it is checked on a staged copy before it is made, and a "
                         "random choice would differ between the two runs")


def keywords(text: str) -> list[str]:
    """The bare SPARQL keywords of ``text`` in order (upper case; strings, IRIs, comments, variables
    and prefixed names left out)."""
    return _keywords(text)


def run_with_timeout(fn: Callable[[], Any], timeout: float | None) -> Any:
    """``fn()`` in a worker thread; :class:`QueryError` after ``timeout`` seconds (None: no limit).
    Ctrl-C while waiting raises KeyboardInterrupt at once."""
    box: dict[str, Any] = {}

    def work() -> None:
        try:
            box["value"] = fn()
        except BaseException as e:          # handed to the caller's thread, without this thread's frames
            box["error"] = e.with_traceback(None)

    worker = threading.Thread(target=work, name="linkkb-sparql", daemon=True)
    worker.start()
    try:
        worker.join(timeout)
    except BaseException:                   # Ctrl-C while waiting: the query is abandoned
        ABANDONED.append(worker)
        raise
    if worker.is_alive():
        ABANDONED.append(worker)
        raise QueryError(f"the query ran longer than {timeout:g} s and was abandoned; narrow it "
                         "(LIMIT, more specific patterns) or allow more time (--timeout SECONDS)")
    if "error" in box:
        raise box["error"]
    return box["value"]


#: Worker threads of abandoned queries, in the order they were given up.
ABANDONED: list[threading.Thread] = []


def running_since(mark: int) -> bool:
    """Whether a query abandoned after ``len(ABANDONED)`` was ``mark`` is still running."""
    return any(t.is_alive() for t in ABANDONED[mark:])


def guarded_query(facts: Any, query: str, timeout: float | None = DEFAULT_TIMEOUT, allow_service: bool = False,
                  reasoner: Any = None, models: Any = None, terms: bool = False, default_graph: Sequence[str] | None = None,
                  named_graphs: Sequence[str] | None = None, base_iri: str | None = None) -> Any:
    """What :meth:`KnowledgeBase.sparql` runs: the checks above, the reasoner's inline functions when
    asked (in-process stores only), then the query under the time limit; the answer as terms or as
    lossless Python values (:func:`linkkb.sparql.results.as_python`)."""
    from linkkb.sparql.functions import reasoner_functions
    from linkkb.sparql.results import as_python

    check(query, allow_service=allow_service)
    functions = None
    if reasoner is not None:
        if not facts.store.capabilities.in_process:
            raise QueryError(f"a {facts.store.kind!r} store runs SPARQL in another process and cannot call a "
                             "reasoner inline; write the answers with kb.infer(...) and query lk:Prediction facts")
        functions = reasoner_functions(facts, models, reasoner)

    if default_graph is None and named_graphs is None and not _names_dataset(query):
        default_graph = named_graphs = facts.store.default_dataset()

    def run():
        try:
            answer = facts.store.query_terms(query, functions=functions, default_graph=default_graph,
                                          named_graphs=named_graphs, base_iri=base_iri)
            return answer if terms else as_python(answer)
        except OSError as e:           # e.g. a SERVICE endpoint that cannot be reached
            why = str(e)               # (raised outside the handler: the store's result objects
        raise QueryError(f"the query failed: {why}")   # must not travel to another thread)

    return run_with_timeout(run, timeout)


def _names_dataset(query: str) -> bool:
    """Whether a query names its own dataset (FROM / FROM NAMED outside strings and comments)."""
    return re.search(r"\bFROM\b", blanked(query), re.IGNORECASE) is not None
