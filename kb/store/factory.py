"""Opening a store by kind: the one factory over the local stores (``store``) and the remote SPARQL
store (``sparql_store``), so neither store module needs to know the other's."""

from __future__ import annotations

from pathlib import Path

from linkkb.ontology import suggest

from linkkb.store.remote import SparqlStore
from linkkb.store.rdflib_store import MemoryStore
from linkkb.store.base import DEFAULT_STORE, STORE_KINDS, Store, StoreError
from linkkb.store.oxigraph_store import OxigraphStore


def open_store(kind: str | None = None, path: str | Path | None = None, read_only: bool = False,
               **options) -> Store:
    """A store by kind (``"oxigraph"``, the default, ``"memory"`` or ``"sparql"``); ``path`` makes
    Oxigraph's on disk (``read_only`` opens it for reading, shared with other readers); ``options``
    go to the remote store (``endpoint=URL``, ``update``, ``gsp``, ``auth``, ``token``: see
    :mod:`linkkb.store.remote`)."""
    kind = kind or DEFAULT_STORE
    if not isinstance(kind, str):
        raise StoreError(f"a store is a kind ({', '.join(STORE_KINDS)}) or a Store object, not {kind!r}")
    options = {k: v for k, v in options.items() if v is not None}
    if kind not in STORE_KINDS:
        near = suggest(kind, STORE_KINDS)
        raise StoreError(f"unknown store {kind!r}; use one of {', '.join(STORE_KINDS)}"
                         + (f" (did you mean {near[0]!r}?)" if near else ""))
    if kind == "sparql":
        return SparqlStore(**options)
    if options:
        raise StoreError(f"store {kind!r} takes no options ({', '.join(options)}); they are for store='sparql'")
    if kind == "memory":
        if path is not None:
            raise StoreError("the rdflib 'memory' store cannot live on disk; use store='oxigraph' with a path")
        return MemoryStore()
    return OxigraphStore(path, read_only=read_only)
