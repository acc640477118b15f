"""Predictions as uncertain facts: writing a distribution as ranked ``lk:Prediction`` nodes with
PROV-O provenance, reading them back, and retracting an observation or a prediction.

Predictions live in their own graph (``urn:linkkb:predicted``), which is never read as training data.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from linkkb.ontology import Distribution, Query, QueryError, Schema
from linkkb.ontology import namespaces as ns

from linkkb.facts.rdf import Run, check_iri, new_iri, now, run_iri

if TYPE_CHECKING:
    from linkkb.facts.core import Facts


def node_kind(facts: "Facts", iri: str) -> str | None:
    """``lk:Observation`` or ``lk:Prediction`` when ``iri`` is one in the KB, else None."""
    check_iri(iri)
    rows = facts.store.query(f"SELECT ?t WHERE {{ GRAPH ?g {{ <{iri}> a ?t }} }}")
    types = {str(r["t"]) for r in rows}
    for t in (ns.OBSERVATION, ns.PREDICTION):
        if t in types:
            return t
    return None


def write_predictions(facts: "Facts", about: str, distribution: Distribution,
                      run: "Run | str | None" = None, top_k: int | None = None) -> list[str]:
    """Write a distribution as prediction nodes about an observation; returns their IRIs."""
    facts.check_writable()
    if node_kind(facts, about) != ns.OBSERVATION:
        raise QueryError(f"<{about}> is not an observation of this KB; predictions must be about one")
    if run is None:
        run = Run(new_iri(ns.RUN_PREFIX + (distribution.reasoner or "prediction") + "-"),
                  label=f"{distribution.reasoner or 'unknown'} answer", reasoner=distribution.reasoner)
    elif isinstance(run, str):
        run = Run(run_iri(run), label=run, reasoner=distribution.reasoner)
    stamp = now()
    lines = list(run.lines(ns.PREDICTED_GRAPH))
    nodes = []
    items = distribution.top(top_k if top_k is not None else len(distribution))
    for rank, (value, prob) in enumerate(items, 1):
        values = value if isinstance(value, tuple) else (value,)
        ids = [facts.schema.value_id(r, v) for r, v in zip(distribution.roles, values)]
        node = new_iri(ns.PRED_PREFIX)
        lines.extend(facts.encoder.prediction(node, about, ids, prob, rank, run.iri, stamp))
        nodes.append(node)
    facts.store.add_nquads(lines)
    return nodes


def predictions(facts: "Facts", about: str | None = None) -> list[dict]:
    """Stored predictions (about one observation when given): about, values, probability, rank, run."""
    where = f"VALUES ?about {{ <{about}> }}" if about else ""
    rows = facts.store.query(f"""
        SELECT ?p ?about ?value ?prob ?rank ?run WHERE {{ GRAPH <{ns.PREDICTED_GRAPH}> {{
          ?p a lk:Prediction ; lk:about ?about ; lk:value ?value ; lk:probability ?prob ;
             lk:rank ?rank ; prov:wasGeneratedBy ?run }} {where} }}""")
    out: dict[str, dict] = {}
    iri_to_id = facts.encoder.iri_to_id
    for r in rows:
        d = out.setdefault(str(r["p"]), {"iri": str(r["p"]), "about": str(r["about"]), "values": [],
                                         "probability": r["prob"], "rank": r["rank"], "run": str(r["run"])})
        gid = iri_to_id.get(str(r["value"]))
        if gid is not None:
            d["values"].append(facts.schema.value_name(gid))
    for d in out.values():
        d["values"].sort(key=lambda rv: facts.schema.role_id(rv[0]))
    return sorted(out.values(), key=lambda d: (d["about"], d["run"], d["rank"]))


def retract(facts: "Facts", iri: str) -> int:
    """Remove an observation (with the predictions about it) or a prediction; returns the triples removed."""
    facts.check_writable()
    kind = node_kind(facts, iri)
    if kind is None:
        raise QueryError(f"nothing to retract: <{iri}> is neither an observation nor a prediction of this KB")
    if kind == ns.OBSERVATION:
        facts.mark_data_changed()
    before = facts.store.count()
    facts.store.update(f"""
        DELETE {{ GRAPH ?g {{ ?s ?p ?o }} }} WHERE {{
          {{ VALUES ?s {{ <{iri}> }} }} UNION {{ GRAPH <{ns.PREDICTED_GRAPH}> {{ ?s lk:about <{iri}> }} }}
          GRAPH ?g {{ ?s ?p ?o }} }}""")
    return before - facts.store.count()


def write_answer(facts: "Facts", about: str, query: Query, distribution: Distribution, model: Any,
                 model_hash: str) -> list[str]:
    """Write a reasoner's answer as predictions about ``about``, with the run's reasoner, version,
    model hash and the evidence the query conditioned on as provenance."""

    evidence = tuple(facts.encoder.value_iris[facts.value_id(r, v)] for r, v in evidence_pairs(facts.schema, query))
    run = Run(new_iri(ns.RUN_PREFIX + model.name + "-"), label=f"{model.name} answer",
              reasoner=model.name, version=model.version, model_hash=model_hash, evidence=evidence)
    return write_predictions(facts, about, distribution, run)


def evidence_pairs(schema: Schema, q: Query) -> list[tuple[str, str]]:
    """Every (role, value) a query conditions on, hard or soft with positive weight (provenance)."""
    out = []
    for r, v in q.known:
        if isinstance(v, str):
            out.append(schema.canonical(r, v))
        else:
            out.extend(schema.canonical(r, x) for x, p in v if p > 0)
    return list(dict.fromkeys(out))
