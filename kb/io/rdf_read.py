"""RDF files (Turtle, N-Quads, N-Triples, TriG, JSON-LD) read back into observations.

The file is parsed by Oxigraph's parsers, which keep every term as written (no conversion of
literals to Python values, so nothing is lost or reformatted) and name the line and column of a
syntax error. Each node typed ``lk:Observation`` (outside the predictions graph) becomes one
observation: ``lk:ofObject``, ``lk:instanceId``, ``prov:wasGeneratedBy`` and ``prov:generatedAtTime``
its identity and provenance, every other ``lk:`` property a role with a value IRI
(``val:ROLE/VALUE``) or a literal value name.

Everything else the file says about an observation is kept, not dropped: labels in any language,
literals of any datatype, other vocabularies' properties, and blank nodes with what the file says
about them. Those triples travel with the observation as its ``extra`` and are written with it into
the observed graph, so SPARQL sees them and an export gives them back. A blank node becomes a fresh
IRI under ``urn:linkkb:bnode:`` (a Skolem IRI, RDF 1.1 section 3.5): a blank node cannot be named
again by a later write, and remote stores scope blank nodes per request. A literal whose text is not
of its XSD datatype (``"abc"^^xsd:integer``) is refused, naming the file's line. Triples about other
nodes (run nodes, predictions, anything not reached from an observation) are not read.
"""

from __future__ import annotations

import re
import uuid
from pathlib import Path
from urllib.parse import unquote

from linkkb.ontology import DataFormatError, Observation
from linkkb.ontology import namespaces as ns

from linkkb.facts.rdf import normalise_time, strip_prefix

#: RDF input formats by name; short aliases accepted.
RDF_FORMATS = {"turtle": "TURTLE", "ttl": "TURTLE", "nquads": "N_QUADS", "nq": "N_QUADS", "nt": "N_TRIPLES",
               "ntriples": "N_TRIPLES", "trig": "TRIG", "json-ld": "JSON_LD", "jsonld": "JSON_LD"}

BNODE_PREFIX = "urn:linkkb:bnode:"

# structural properties of an observation node (everything else under lk: is a role)
_STRUCTURAL = {ns.OF_OBJECT, ns.INSTANCE_ID, ns.RDF_TYPE, ns.PROV_GENERATED_BY, ns.PROV_GENERATED_AT}

_INTEGER = r"[+-]?[0-9]+"
_DECIMAL = r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)"
_DOUBLE = r"(" + _DECIMAL + r"([eE][+-]?[0-9]+)?|[+-]?INF|NaN)"
_ZONE = r"(Z|[+-]((0[0-9]|1[0-3]):[0-5][0-9]|14:00))?"
_DATE = r"-?[0-9]{4,}-(0[1-9]|1[0-2])-(0[1-9]|[12][0-9]|3[01])"
_TIME = r"(([01][0-9]|2[0-3]):[0-5][0-9]:[0-5][0-9](\.[0-9]+)?|24:00:00(\.0+)?)"
#: The lexical forms of the XSD datatypes a literal is checked against (others are kept as written).
LEXICAL = {name: re.compile(pattern + r"\Z") for name, pattern in {
    "integer": _INTEGER, "int": _INTEGER, "long": _INTEGER, "short": _INTEGER, "byte": _INTEGER,
    "nonNegativeInteger": r"(\+?[0-9]+|-0+)", "positiveInteger": r"\+?0*[1-9][0-9]*",
    "decimal": _DECIMAL, "double": _DOUBLE, "float": _DOUBLE, "boolean": r"(true|false|1|0)",
    "date": _DATE + _ZONE, "dateTime": _DATE + "T" + _TIME + _ZONE, "time": _TIME + _ZONE,
}.items()}


def read_rdf_observations(path: str | Path, format: str | None = None) -> list[Observation]:
    """The lk:Observation nodes of an RDF file as observations in the names the file uses (role =
    local name after ``lk:``, value = the last IRI segment after ``val:ROLE/``), each with the other
    triples the file says about it (see the module doc)."""
    import pyoxigraph as ox

    path = Path(path)
    fmt = RDF_FORMATS.get((format or path.suffix.lstrip(".")).lower())
    if fmt is None:
        raise DataFormatError(f"{path}: unknown RDF format {format!r}; use one of {', '.join(sorted(RDF_FORMATS))}")
    try:
        quads = list(ox.parse(path=str(path), format=getattr(ox.RdfFormat, fmt)))
    except SyntaxError as e:
        where = f"{path}:{e.lineno}" if e.lineno else str(path)
        text = str(e.msg if hasattr(e, "msg") else e).split(": ", 1)[-1]
        raise DataFormatError(f"{where}: cannot parse as {fmt.lower().replace('_', '-')}: {text}") from None
    except (OSError, ValueError) as e:
        raise DataFormatError(f"{path}: cannot read as {fmt.lower().replace('_', '-')}: {e}") from None
    about: dict[object, list] = {}
    observations = []
    for q in quads:
        if str(q.graph_name) == f"<{ns.PREDICTED_GRAPH}>":
            continue
        about.setdefault(q.subject, []).append((q.predicate, q.object))
        if q.predicate.value == ns.RDF_TYPE and getattr(q.object, "value", None) == ns.OBSERVATION:
            observations.append(q.subject)
    if not observations:
        raise DataFormatError(f"{path}: no linkkb observations (nodes typed lk:Observation, {ns.OBSERVATION}) "
                              f"among its {len(quads)} triples, so nothing would be imported; linkkb imports "
                              f"observation nodes such as <urn:linkkb:obs:1> a <{ns.OBSERVATION}> ; "
                              f"<{ns.role_iri('class')}> <{ns.VAL}class/cup> (the model: "
                              "python -c 'import linkkb.facts.rdf; help(linkkb.facts.rdf)'; or use JSONL)")
    lines = _Lines(path)
    return [_observation(node, about, path, lines) for node in sorted(dict.fromkeys(observations), key=str)]


def _observation(node, about: dict, path: Path, lines: "_Lines") -> Observation:
    import pyoxigraph as ox

    pairs, object_id, instance_id, time, source, extra = [], None, None, None, None, []
    skolem: dict[object, str] = {}
    iri = node.value if isinstance(node, ox.NamedNode) else None
    for p, o in sorted(about.get(node, []), key=lambda t: (t[0].value, str(t[1]))):
        p_iri = p.value
        if p_iri == ns.OF_OBJECT:
            object_id = strip_prefix(o.value, ns.OBJECT_PREFIX)
        elif p_iri == ns.INSTANCE_ID:
            instance_id = o.value
        elif p_iri == ns.PROV_GENERATED_AT:
            _check_literal(o, path, lines, node)
            try:
                time = normalise_time(o.value)
            except DataFormatError as e:
                raise DataFormatError(f"{lines.where(o)}: {e}") from None
        elif p_iri == ns.PROV_GENERATED_BY:
            source = strip_prefix(o.value, ns.RUN_PREFIX)
        elif p_iri == ns.RDF_TYPE and getattr(o, "value", None) == ns.OBSERVATION:
            continue
        elif p_iri.startswith(ns.LK) and p_iri not in _STRUCTURAL:
            pairs.append(_pair(p_iri[len(ns.LK):], o, node, lines))
        else:
            extra.extend(_triples("", p, o, about, skolem, path, lines, node))
    if not pairs:
        raise DataFormatError(f"{path}: observation {node} has no role values")
    if object_id is None:
        object_id = iri or str(node)
    return Observation(tuple(dict.fromkeys(pairs)), object_id, instance_id, time, source, iri, tuple(extra))


def _pair(role: str, o, node, lines: "_Lines") -> tuple[str, str]:
    import pyoxigraph as ox

    if isinstance(o, ox.Literal):
        return role, o.value
    text, prefix = str(getattr(o, "value", o)), f"{ns.VAL}{role}/"
    if not isinstance(o, ox.NamedNode) or not text.startswith(prefix):
        raise DataFormatError(f"{lines.where(o)}: observation {node}: value {o} of role {role!r} "
                              f"is not a value IRI ({prefix}...)")
    return role, unquote(text[len(prefix):])


def _triples(subject: str, p, o, about: dict, skolem: dict, path: Path, lines: "_Lines", node) -> list:
    """The N-Triples terms of one extra triple, and of what the file says about its blank node."""
    import pyoxigraph as ox

    if isinstance(o, ox.Literal):
        _check_literal(o, path, lines, node)
        return [(subject, str(p), str(o))]
    if not isinstance(o, ox.BlankNode):
        return [(subject, str(p), str(o))]
    if o in skolem:                         # already written (a cycle or a node reached twice)
        return [(subject, str(p), skolem[o])]
    name = skolem[o] = f"<{BNODE_PREFIX}{uuid.uuid4().hex}>"
    out = [(subject, str(p), name)]
    for p2, o2 in sorted(about.get(o, []), key=lambda t: (t[0].value, str(t[1]))):
        out.extend(_triples(name, p2, o2, about, skolem, path, lines, node))
    return out


def _check_literal(o, path: Path, lines: "_Lines", node) -> None:
    """Refuse a literal whose text is not of its XSD datatype, naming the file's line."""
    datatype = o.datatype.value if getattr(o, "datatype", None) is not None else ""
    if not datatype.startswith(ns.XSD):
        return
    pattern = LEXICAL.get(datatype[len(ns.XSD):])
    if pattern is not None and not pattern.match(o.value):
        raise DataFormatError(f"{lines.where(o)}: {o} is not a valid xsd:{datatype[len(ns.XSD):]} "
                              f"(on observation {node})")


class _Lines:
    """Finds the line of a file where a term is written (the parser reports lines of syntax
    errors only): the first line holding its quoted text, else the file's name alone."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._text: list[str] | None = None

    def where(self, term) -> str:
        if self._text is None:
            try:
                self._text = self.path.read_text(encoding="utf-8").splitlines()
            except (OSError, UnicodeDecodeError):
                self._text = []
        value = getattr(term, "value", str(term))
        needles = [f'"{value}"', f"'{value}'", f"<{value}>"]
        for n, line in enumerate(self._text, 1):
            if any(needle in line for needle in needles):
                return f"{self.path}:{n}"
        return str(self.path)

