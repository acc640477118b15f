"""SPARQL functions that call a reasoner inline, registered per query:

    BIND (lk:predict(?obs, lk:location) AS ?where)              # the most probable value (an IRI)
    BIND (lk:probability(?obs, lk:location, ?where) AS ?p)      # P(value | the observation's other pairs)

``?obs`` is an observation node; the reasoner answers its role from every other pair of that
observation. Use with ``kb.sparql(query, reasoner="link-ar")``.

Which stores support it: the in-process stores only. pyoxigraph (``Store.query(...,
custom_functions=...)``, pyoxigraph >= 0.4) and rdflib (``rdflib.plugins.sparql.operators.
register_custom_function``) both evaluate extension functions in the query engine. A remote SPARQL
endpoint (``oxigraph serve``, Fuseki, GraphDB) runs the query in another process and cannot call back
into Python, so there the answers must be written first (``kb.infer``) and read as lk:Prediction facts.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

from linkkb.ontology import Query
from linkkb.ontology import namespaces as ns

from linkkb.store.base import IRI

if TYPE_CHECKING:
    from linkkb.facts.core import Facts
    from linkkb.models.cache import ModelCache

PREDICT = ns.LK + "predict"
PROBABILITY = ns.LK + "probability"


def reasoner_functions(facts: "Facts", models: "ModelCache", reasoner: "str | Any") -> dict[str, Callable]:
    """The functions for one reasoner: IRI -> python callable over python values (IRIs as str)."""
    model = models.resolve(reasoner)
    pairs_cache: dict[str, list] = {}
    answers: dict[tuple[str, str], Any] = {}

    def pairs_of(obs: str) -> list:
        if obs not in pairs_cache:
            rows = facts.store.query(f"SELECT ?p ?o WHERE {{ GRAPH <{ns.OBSERVED_GRAPH}> {{ <{obs}> ?p ?o }} }}")
            ids, *_ = facts.encoder.decode_parts(obs, [(str(r["p"]), r["o"]) for r in rows])
            pairs_cache[obs] = [facts.schema.value_name(g) for g in ids]
        return pairs_cache[obs]

    def answer(obs, role_iri):
        if not isinstance(obs, str) or not isinstance(role_iri, str) or not role_iri.startswith(ns.LK):
            return None
        role = facts.schema.role(role_iri[len(ns.LK):]).name
        key = (obs, role)
        if key not in answers:
            pairs = [(r, v) for r, v in pairs_of(obs) if r != role]
            answers[key] = models.answer(model, [Query.make(pairs, role)], None)[0] if pairs else None
        return answers[key], role

    def predict(obs, role_iri):
        got = answer(obs, role_iri)
        if not got or got[0] is None or not len(got[0]):
            return None
        dist, role = got
        return IRI(facts.encoder.value_iris[facts.schema.value_id(role, dist.values[0])])

    def probability(obs, role_iri, value_iri):
        got = answer(obs, role_iri)
        if not got or got[0] is None or not isinstance(value_iri, str):
            return None
        dist, role = got
        gid = facts.encoder.iri_to_id.get(str(value_iri))
        if gid is None:
            return None
        r, v = facts.schema.value_name(gid)
        return float(dist[v]) if r == role and v in dist.values else 0.0

    return {PREDICT: predict, PROBABILITY: probability}
