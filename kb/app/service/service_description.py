"""The SPARQL 1.1 Service Description of ``/sparql`` (https://www.w3.org/TR/sparql11-service-description/),
answered to a GET without a query: the endpoint, the languages it takes (updates only when the service
accepts them), the result and graph formats it writes, that its default graph is the union of the
KB's graphs, and the KB's named graphs. Written by pyoxigraph in the format ``Accept`` asks for
(Turtle without a preference)."""

from __future__ import annotations

from typing import Any

from starlette.responses import Response

from linkkb.ontology import namespaces as ns

SD = "http://www.w3.org/ns/sparql-service-description#"
FORMATS = "http://www.w3.org/ns/formats/"
RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"
#: The result and graph formats /sparql writes, as the W3C format IRIs name them.
WRITES = ("SPARQL_Results_JSON", "SPARQL_Results_XML", "SPARQL_Results_CSV", "SPARQL_Results_TSV", "Turtle",
          "N-Triples", "N-Quads", "TriG", "RDF_XML", "JSON-LD")


def description_triples(endpoint: str, updates: bool, graphs: list[str]) -> list:
    """The description as pyoxigraph triples."""
    import pyoxigraph as ox

    def sd(name: str) -> Any:
        return ox.NamedNode(SD + name)

    service, dataset, default = ox.BlankNode(), ox.BlankNode(), ox.BlankNode()
    out = [ox.Triple(service, ox.NamedNode(RDF_TYPE), sd("Service")),
           ox.Triple(service, sd("endpoint"), ox.NamedNode(endpoint)),
           ox.Triple(service, sd("supportedLanguage"), sd("SPARQL11Query")),
           ox.Triple(service, sd("feature"), sd("UnionDefaultGraph")),
           ox.Triple(service, sd("defaultDataset"), dataset),
           ox.Triple(dataset, ox.NamedNode(RDF_TYPE), sd("Dataset")),
           ox.Triple(dataset, sd("defaultGraph"), default),
           ox.Triple(default, ox.NamedNode(RDF_TYPE), sd("Graph"))]
    if updates:
        out.append(ox.Triple(service, sd("supportedLanguage"), sd("SPARQL11Update")))
    out += [ox.Triple(service, sd("resultFormat"), ox.NamedNode(FORMATS + f)) for f in WRITES]
    for g in graphs:
        named = ox.BlankNode()
        out += [ox.Triple(dataset, sd("namedGraph"), named), ox.Triple(named, sd("name"), ox.NamedNode(g))]
    return out


def describe(endpoint: str, updates: bool, fmt: str) -> Response:
    """The description of the endpoint at ``endpoint`` in format ``fmt`` (a key of
    :data:`linkkb.sparql.results.GRAPH_FORMATS`, negotiated by the caller)."""
    import pyoxigraph as ox

    from linkkb.sparql.results import GRAPH_FORMATS, prefixes

    rformat = getattr(ox.RdfFormat, GRAPH_FORMATS[fmt])
    triples: Any = description_triples(endpoint, updates, [ns.OBSERVED_GRAPH, ns.PREDICTED_GRAPH])
    if rformat.supports_datasets:
        triples = [ox.Quad(t.subject, t.predicate, t.object, ox.DefaultGraph()) for t in triples]
    kw = {"prefixes": {"sd": SD, "formats": FORMATS, **prefixes()}} if fmt in ("ttl", "trig") else {}
    return Response(ox.serialize(triples, format=rformat, **kw), media_type=rformat.media_type,
                    headers={"Vary": "Accept"})
