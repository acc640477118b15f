"""The KB's facts: one RDF store under one schema, the codec that validates observations against it,
the data version that stored models are checked against, and the write guard.

:class:`Facts` is the state the readers and writers of :mod:`linkkb.facts`, :mod:`linkkb.io` and
:mod:`linkkb.sparql` work on; :class:`linkkb.KnowledgeBase` holds one and keeps the user's verbs.
Helpers take a ``Facts`` (not the knowledge base), so nothing below the facade imports it and no
helper climbs back into it. ``Facts`` is state and its guards only; what reads or writes the store
lives in the modules beside it (:mod:`linkkb.facts.reading`, :mod:`linkkb.facts.writing`, ...), which
take a ``Facts`` as their first argument.
"""

from __future__ import annotations

import uuid
from pathlib import Path
from linkkb.ontology import Observation, Schema, SchemaError, load_schema

from linkkb.facts.encoding import ObservationCodec
from linkkb.facts.rdf import Encoder
from linkkb.store import folder as kbfolder
from linkkb.store.base import Store, StoreError
from linkkb.store.factory import open_store

STORE_DIR = "oxigraph"


class Facts:
    """Observed and predicted facts in one store, under one schema."""

    def __init__(self, store: Store, schema: Schema, name: str = "", path: Path | None = None,
                 data_version: str = "", read_only: bool = False) -> None:
        self.store = store
        self.schema = schema
        self.codec = ObservationCodec(schema)
        self.name = name
        self.path = path
        self.data_version = data_version
        self.read_only = read_only
        self.writes = 0                 # committed observation writes through this object

    @classmethod
    def open(cls, path: Path | None, schema: "str | Path | Schema | None", store: "str | Store | None",
             name: str, endpoint: str | None, read_only: bool) -> "Facts":
        """The facts of a KB folder (its kb.json gives schema, name, data version and store), or new
        ones; a new folder gets its kb.json written."""
        meta = kbfolder.read_meta(path) if path is not None else None
        options: dict = {}
        if meta is not None:
            stored = Schema.from_dict(meta["schema"])
            if schema is not None and load_schema(schema) != stored:
                raise SchemaError(f"the KB at {path} uses schema {stored.name!r}, not "
                                  f"{load_schema(schema).name!r}; open it without a schema or use another folder")
            sch, name, version = stored, name or meta.get("name", ""), str(meta.get("data_version", ""))
            store = store or meta.get("store", "oxigraph")
            options = meta.get("store_options", {}) if store == meta.get("store") else {}
        else:
            sch, version = load_schema("link" if schema is None else schema), ""
        if not isinstance(store, Store):
            if endpoint is not None:
                options = {"endpoint": endpoint}
            local = path / STORE_DIR if path is not None and store != "sparql" else None
            store = open_store(store, local, read_only=read_only, **options)
        facts = cls(store, sch, name, path, version, read_only)
        if path is not None and meta is None:
            facts.write_meta()
        return facts

    # ---- encoding --------------------------------------------------------------------------------
    @property
    def encoder(self) -> Encoder:
        """The schema's RDF encoder: value ids <-> value IRIs, observation and prediction N-Quads."""
        return self.codec.encoder

    def value_id(self, role: str, value: str) -> int:
        """The value id of ``value`` of ``role`` (labels and synonyms resolved, cached)."""
        return self.codec.value_id(role, value)

    def encode(self, observation: Observation, where: str) -> list[int]:
        """Sorted unique value ids of an observation, validated; an error names it by ``where``."""
        return self.codec.encode(observation, where)

    def adopt_schema(self, schema: Schema) -> None:
        """Use ``schema`` from now on (an import into an empty KB with ``schema="infer"``); kb.json
        follows with the data the import writes. Models made for the old schema notice by identity."""
        self.schema = schema
        self.codec = ObservationCodec(schema)

    # ---- the write guard and the data version ------------------------------------------------------
    def check_writable(self) -> None:
        """Raise :class:`StoreError` when the KB is open read-only."""
        if self.read_only:
            raise StoreError(f"the KB at {self.path} is open read-only; open it without read_only to change it")

    def write_meta(self) -> None:
        """Write kb.json as the facts are now (temp file + rename)."""
        assert self.path is not None
        self.check_writable()
        kbfolder.write_meta(self.path, self.name, self.store, self.data_version, self.schema)

    def mark_data_changed(self) -> None:
        """A new data version, written BEFORE the observed facts change: a crash in between can make
        a stored model look stale, never fresh."""
        self.data_version = uuid.uuid4().hex
        if self.path is not None:
            self.write_meta()
