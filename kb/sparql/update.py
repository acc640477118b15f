"""What ``KnowledgeBase.update`` needs beside the store: the protocol's update dataset written into
the update, and the schema check of the observations an update touched.

**The update dataset.** The SPARQL 1.1 Protocol's ``using-graph-uri`` / ``using-named-graph-uri``
parameters mean ``USING <g>`` / ``USING NAMED <g>`` in every ``DELETE/INSERT ... WHERE`` operation of
the request (https://www.w3.org/TR/sparql11-protocol/#update-dataset). No store of the KB takes
them as arguments, so :func:`with_using` writes the clauses before each operation's top-level
``WHERE`` (found with strings, IRIs and comments blanked out; ``DELETE WHERE`` takes none). An update
that names its own dataset (``USING``, ``WITH``) as well is refused, as the protocol requires.

**The schema check.** :func:`schema_problems` compares the observed graph before and after the
update, and checks every observation whose facts changed: each role property holds a known value of
that role, a single-valued role holds at most one, role facts never outlive the node's
``a lk:Observation``, and an observation keeps at least one role fact and at most one readable
``prov:generatedAtTime`` (so the histories of object memory and a re-import can always read it).
``KnowledgeBase.update`` runs the update on a staged copy of the store first and
makes it only when this finds nothing, so a refused update changes nothing.

**Observation facts stay in the observed graph.** Queries read the union of all graphs as their
default graph, so a role fact written into the store's own default graph (``INSERT DATA`` without
``GRAPH``) or into another named graph would give an observation a second class as SPARQL sees it,
unchecked. :func:`stray_observation_facts` finds role facts and ``a lk:Observation`` seen through the
union but not held in the observed graph; an update that adds any is refused, naming the graph to
write them into. Other triples (no role property) may go into the default graph or any graph.
"""

from __future__ import annotations

import re
from typing import Any, Iterable, Mapping, Sequence

from linkkb.ontology import LinkKBError, QueryError
from linkkb.ontology import namespaces as ns

from linkkb.sparql.guard import blanked
from linkkb.store.base import Store

_TOKEN = re.compile(r"[{}]|(?<![\w?$:.\-])[A-Za-z]+(?![\w:\-])")
_IRI = re.compile(r"[A-Za-z][A-Za-z0-9+.\-]*:[^<>\"{}|^`\\\s]*")


def check_graph_iris(iris: Sequence[str], parameter: str) -> list[str]:
    """The graph IRIs of a protocol parameter, each checked to be an absolute IRI."""
    for iri in iris:
        if not _IRI.fullmatch(iri):
            raise QueryError(f"{parameter}={iri!r} is not an absolute IRI")
    return list(iris)


def with_using(update: str, graphs: Sequence[str] = (), named: Sequence[str] = ()) -> str:
    """``update`` with ``USING <g>`` for each of ``graphs`` and ``USING NAMED <g>`` for each of
    ``named`` before the top-level ``WHERE`` of each of its DELETE/INSERT operations."""
    graphs = check_graph_iris(graphs, "using-graph-uri")
    named = check_graph_iris(named, "using-named-graph-uri")
    if not graphs and not named:
        return update
    clause = " ".join([f"USING <{g}>" for g in graphs] + [f"USING NAMED <{g}>" for g in named]) + " "
    text, depth, previous, cuts = blanked(update), 0, "", []
    for m in _TOKEN.finditer(text):
        token = m.group(0)
        if token == "{":
            depth += 1
        elif token == "}":
            depth -= 1
        elif depth == 0:
            word = token.upper()
            if word in ("USING", "WITH"):
                raise QueryError(f"the update names its own dataset ({word}) and the request gives "
                                 "using-graph-uri / using-named-graph-uri; give one or the other")
            if word == "WHERE" and previous != "DELETE":
                cuts.append(m.start())
            previous = word
            continue
        previous = token
    for at in reversed(cuts):
        update = update[:at] + clause + update[at:]
    return update


def schema_problems(before: Iterable[tuple], after: Iterable[tuple], roles: Mapping[str, bool],
                    value_roles: Mapping[str, str]) -> list[str]:
    """What is wrong with the observations whose facts differ between ``before`` and ``after``
    (sets of (subject, predicate, object) of the observed graph). ``roles``: role IRI -> whether
    single-valued; ``value_roles``: value IRI -> the role IRI it belongs to."""
    before, after = set(before), set(after)
    touched = {t[0] for t in before ^ after}
    facts: dict[str, list[tuple[str, object]]] = {s: [] for s in touched}
    for s, p, o in after:
        if s in facts:
            facts[s].append((str(p), o))
    problems = []
    for s in sorted(touched):
        pairs = facts[s]
        typed = (ns.RDF_TYPE, ns.OBSERVATION) in [(p, str(o)) for p, o in pairs]
        held = [(p, o) for p, o in pairs if p in roles]
        if held and not typed:
            problems.append(f"<{s}> keeps role facts but is no longer an lk:Observation")
            continue
        if typed:
            problems.extend(_observation_problems(s, pairs, held))
        for p, o in held:
            if value_roles.get(str(o)) != p:
                shown = f"<{o}>" if type(o).__name__ == "IRI" else repr(o)
                problems.append(f"<{s}> <{p}> {shown}: not a value of that role in the schema")
        for p, single in roles.items():
            values = sorted(str(o) for q, o in held if q == p)
            if single and len(values) > 1:
                problems.append(f"<{s}> has {len(values)} values of the single-valued role <{p}>: "
                                + ", ".join(values))
    return problems


def _observation_problems(node: str, pairs: list[tuple[str, object]], held: list) -> list[str]:
    """What makes an ``lk:Observation`` node unreadable: no role fact at all, or a
    ``prov:generatedAtTime`` that is not one readable ISO-8601 time."""
    from linkkb.facts.rdf import normalise_time

    out = [] if held else [f"<{node}> is an lk:Observation with no role facts (an observation reports at "
                           "least one role=value)"]
    times = [o for p, o in pairs if p == ns.PROV_GENERATED_AT]
    if len(times) > 1:
        out.append(f"<{node}> has {len(times)} prov:generatedAtTime values (an observation has one time)")
    for t in times:
        try:
            normalise_time(str(t))
        except LinkKBError:
            out.append(f"<{node}> prov:generatedAtTime {str(t)!r} is not an ISO-8601 time "
                       "(e.g. 2026-12-12T10:00:00Z)")
    return out


def staged_changes(store: "Store", update: str, base_iri: str | None, roles: Mapping[str, bool],
                   value_roles: Mapping[str, str]) -> int:
    """Run ``update`` on a staged copy of ``store`` and return how many observed facts it would add
    or remove; raise :class:`QueryError` naming the problems when it would leave an observation
    invalid (see :func:`schema_problems`). ``store`` itself is not touched."""
    staged = store.staged_copy()
    try:
        try:
            staged.update(update, base_iri=base_iri)
        except LinkKBError:
            raise
        except Exception as e:  # noqa: BLE001 - on the staged copy: a store's own error (LOAD, rdflib) is the user's
            raise QueryError(f"the update failed: {e}") from None
        before, after = set(store.triples(ns.OBSERVED_GRAPH)), set(staged.triples(ns.OBSERVED_GRAPH))
        strays = stray_observation_facts(staged, roles) - stray_observation_facts(store, roles)
    finally:
        staged.close()
    if strays:
        raise QueryError(stray_message(strays))
    problems = schema_problems(before, after, roles, value_roles)
    if problems:
        more = f" (and {len(problems) - 3} more)" if len(problems) > 3 else ""
        raise QueryError("the update was refused, nothing changed: it would leave observations invalid "
                         "under the schema: " + "; ".join(problems[:3]) + more)
    return len(before ^ after)


def stray_observation_facts(store: "Store", roles: Mapping[str, bool]) -> set[tuple[str, str, object]]:
    """Observation facts (a role property, or ``a lk:Observation``) that SPARQL sees through the
    union default graph but that are not in the observed graph: written into the store's own
    default graph (an update without ``GRAPH``) or into another named graph. Each is (subject,
    predicate, object as a python value)."""
    if not roles:
        return set()
    values = " ".join(f"<{p}>" for p in roles)
    rows = store.query(f"""SELECT ?s ?p ?o WHERE {{
        {{ VALUES ?p {{ {values} }} ?s ?p ?o }}
        UNION {{ VALUES (?p ?o) {{ (<{ns.RDF_TYPE}> <{ns.OBSERVATION}>) }} ?s ?p ?o }}
        FILTER NOT EXISTS {{ GRAPH <{ns.OBSERVED_GRAPH}> {{ ?s ?p ?o }} }} }}""")
    return {(str(r["s"]), str(r["p"]), r["o"]) for r in rows}


def stray_message(strays: set[tuple[str, str, object]]) -> str:
    """The refusal of an update that writes observation facts outside the observed graph."""
    shown = "; ".join(f"<{s}> <{p}> " + (f"<{o}>" if type(o).__name__ == "IRI" else repr(o))
                      for s, p, o in sorted(strays, key=str)[:3])
    more = f" (and {len(strays) - 3} more)" if len(strays) > 3 else ""
    return ("the update was refused, nothing changed: it writes observation facts outside the observed graph "
            f"<{ns.OBSERVED_GRAPH}> (the default graph SPARQL reads is the union of all graphs, so an observation "
            f"would have facts there that its schema check never saw): {shown}{more}. Write them inside "
            f"GRAPH <{ns.OBSERVED_GRAPH}> {{ ... }}")


def apply_update(facts: Any, sparql: str, allow_network: bool = False, using_graphs: Sequence[str] = (),
                 using_named_graphs: Sequence[str] = (), base_iri: str | None = None) -> int:
    """What :meth:`KnowledgeBase.update` runs: the network check, the protocol's update dataset, the
    staged try against the schema, then the update itself; returns how many observed facts changed."""
    from linkkb.sparql.guard import check_update

    facts.check_writable()
    check_update(sparql, allow_network=allow_network)
    text = with_using(sparql, using_graphs, using_named_graphs)
    roles, values = facts.encoder.role_iris, facts.encoder.value_iris
    single = {iri: not role.multi_valued for iri, role in zip(roles, facts.schema.roles)}
    owner = {iri: roles[int(facts.schema.value_role[g])] for g, iri in enumerate(values)}
    changed = staged_changes(facts.store, text, base_iri, single, owner)
    if changed:
        facts.mark_data_changed()
    facts.store.update(text, base_iri=base_iri)
    return changed
