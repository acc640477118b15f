"""What the schema file says beyond roles and values: categories of classes and reference colors.

- Categories (``lk:Category``, SKOS concepts): ``class:cup skos:broader category:dishes`` and
  ``category:dishes skos:broader category:kitchenware``; a category's members are the class values
  below it, through any number of narrower categories.
- Reference colors (``lk:srgb "#rrggbb"`` on color values), for naming colors from RGB readings.

Read from the same Turtle file as the schema (``ontology/link.ttl`` for ``"link"``), once per file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from . import namespaces as ns
from .errors import SchemaError
from .schema import BUILTIN

CATEGORY = ns.LK + "Category"
SRGB = ns.LK + "srgb"
BROADER = ns.SKOS + "broader"


@dataclass(frozen=True)
class Category:
    """A named set of class values: its name, its labels (preferred first) and its member classes."""

    name: str
    labels: tuple[str, ...]
    members: tuple[str, ...]
    broader: tuple[str, ...] = ()
    comment: str = ""


@dataclass(frozen=True)
class Vocabulary:
    categories: dict[str, Category] = field(default_factory=dict)
    srgb: dict[str, tuple[int, int, int]] = field(default_factory=dict)   # color value -> (r, g, b)


def load_vocabulary(spec: "str | Path" = "link") -> Vocabulary:
    """Categories and reference colors of a schema file (``"link"`` or a Turtle path).
    A file without them gives an empty :class:`Vocabulary`."""
    path = BUILTIN.get(str(spec), Path(spec))
    return _load(str(Path(path).resolve()))


@lru_cache(maxsize=8)
def _load(path: str) -> Vocabulary:
    import rdflib

    g = rdflib.Graph()
    try:
        g.parse(path, format="turtle")
    except Exception as e:  # rdflib raises many parser exception types
        raise SchemaError(f"cannot parse schema file {path}: {e}") from None
    SKOS = rdflib.Namespace(ns.SKOS)
    broader = rdflib.URIRef(BROADER)
    cats = set(g.subjects(rdflib.RDF.type, rdflib.URIRef(CATEGORY)))
    parent: dict = {}
    for s, o in g.subject_objects(broader):
        parent.setdefault(s, set()).add(o)

    def local(node) -> str:
        return str(node).rstrip("/").rsplit("/", 1)[-1]

    def ancestors(node) -> set:
        seen, todo = set(), list(parent.get(node, ()))
        while todo:
            n = todo.pop()
            if n not in seen:
                seen.add(n)
                todo.extend(parent.get(n, ()))
        return seen

    class_prefix = ns.VAL + "class/"
    members: dict = {c: set() for c in cats}
    for node in parent:
        if str(node).startswith(class_prefix):
            for c in ancestors(node):
                if c in members:
                    members[c].add(local(node))
    categories = {}
    for c in cats:
        pref = g.value(c, SKOS.prefLabel)
        labels = ([str(pref)] if pref is not None else [local(c)]) + sorted(str(a) for a in g.objects(c, SKOS.altLabel))
        comment = g.value(c, rdflib.RDFS.comment)
        categories[local(c)] = Category(local(c), tuple(labels), tuple(sorted(members[c])),
                                        tuple(sorted(local(b) for b in parent.get(c, ()))),
                                        str(comment) if comment is not None else "")
    srgb = {}
    for s, o in g.subject_objects(rdflib.URIRef(SRGB)):
        text = str(o).lstrip("#")
        try:
            srgb[local(s)] = (int(text[0:2], 16), int(text[2:4], 16), int(text[4:6], 16))
        except ValueError:
            raise SchemaError(f"{path}: lk:srgb of {local(s)} is {o!r}, not #rrggbb") from None
    return Vocabulary(categories, srgb)
