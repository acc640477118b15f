"""The schema: ordered roles and their values, index maps, and name lookup with suggestions.

A schema is data, not code: it is loaded from a Turtle file shaped like ``ontology/link.ttl`` or from
JSON, or inferred from observations. Reasoners see a schema only through its integer indices: value
``v`` has one global id, ``value_role[v]`` is its role, and ``role_slice(r)`` its role's id range.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from . import namespaces as ns
from .domain import Domain, domain_from_graph
from .errors import SchemaError, UnknownRoleError, UnknownValueError

BUILTIN = {"link": Path(__file__).with_name("link.ttl"), "warehouse": Path(__file__).with_name("warehouse.ttl")}


_SEPARATORS = re.compile(r"[\s\-]+")
_NORMALISED: dict[str, str] = {}        # name -> key: every ask looks its roles and values up by name


def normalise(name: str) -> str:
    """The lookup key of a role or value name: lower case, runs of spaces/hyphens -> ``_``."""
    if type(name) is not str:
        return _SEPARATORS.sub("_", str(name).strip().lower())
    key = _NORMALISED.get(name)
    if key is None:
        if len(_NORMALISED) >= 1 << 16:
            _NORMALISED.clear()
        key = _NORMALISED[name] = _SEPARATORS.sub("_", name.strip().lower())
    return key


READING_DIGITS = 12


def portable_reading(x: float) -> float:
    """``x`` rounded to ``READING_DIGITS`` significant digits: the precision at which readings and
    bin edges are compared.

    A percentile edge is an interpolation whose last bits depend on the CPU and the numpy release
    (one unit in the last place differs between machines), and with repeated readings an edge can
    equal a reading exactly. Compared at 12 digits, an edge and a reading give the same bin on every
    machine, and the shipped edges (written rounded) reproduce everywhere."""
    return float(f"{float(x):.{READING_DIGITS}g}")


@dataclass(frozen=True)
class Bins:
    """How a continuous reading becomes a value: edges between consecutive values (low -> high)."""

    method: str = "fixed"                    # "fixed" or "percentile" (LINK: 33rd/66th percentile)
    edges: tuple[float, ...] = ()
    quantiles: tuple[float, ...] = (33.0, 66.0)
    unit: str = ""


@dataclass(frozen=True)
class Role:
    """One role (property type) with its ordered values."""

    name: str
    values: tuple[str, ...]
    multi_valued: bool = False
    mutable: bool = False
    level: str = "object"                    # "object" (fixed by the physical object) or "instance"
    labels: dict[str, str] = field(default_factory=dict, compare=False)       # value -> label
    synonyms: dict[str, tuple[str, ...]] = field(default_factory=dict, compare=False)
    aliases: tuple[str, ...] = ()            # other names of the role (raw data names, synonyms)
    bins: Bins | None = None

    def bin(self, reading: float) -> str:
        """The value of a continuous reading, by this role's bin edges (strict ``<``, as LINK; both
        compared at ``READING_DIGITS`` significant digits, see ``portable_reading``)."""
        if self.bins is None or len(self.bins.edges) != len(self.values) - 1:
            raise SchemaError(f"role {self.name!r} has no bins for continuous readings")
        r = portable_reading(reading)
        for edge, value in zip(self.bins.edges, self.values):
            if r < portable_reading(edge):
                return value
        return self.values[-1]


class Schema:
    """Ordered roles and values with global value ids."""

    def __init__(self, roles: Sequence[Role], name: str = "custom", domain: Domain | None = None) -> None:
        if not roles:
            raise SchemaError("a schema needs at least one role")
        self.name = name
        self.roles: tuple[Role, ...] = tuple(roles)
        self.role_names: tuple[str, ...] = tuple(r.name for r in self.roles)
        if len(set(self.role_names)) != len(self.role_names):
            raise SchemaError(f"duplicate role names in schema {name!r}")
        self._role_index = {r.name: i for i, r in enumerate(self.roles)}
        self._role_lookup: dict[str, int] = {}
        offsets = [0]
        for i, r in enumerate(self.roles):
            if not r.values:
                raise SchemaError(f"role {r.name!r} has no values")
            if len(set(r.values)) != len(r.values):
                raise SchemaError(f"role {r.name!r} lists a value twice")
            offsets.append(offsets[-1] + len(r.values))
            for alias in (r.name, *r.aliases):
                self._role_lookup.setdefault(normalise(alias), i)
        self._offsets = offsets
        self.n_roles = len(self.roles)
        self.n_values = offsets[-1]
        self.domain: Domain = (domain or Domain()).resolved(self._domain_role, self.role_names)
        for p in self.domain.place_roles:
            r = self.roles[self._role_index[p]]
            if r.multi_valued or not r.mutable:
                raise SchemaError(f"place role {p!r} of schema {name!r} must be single-valued and mutable "
                                  f"(objects move): declare it lk:multiValued false ; lk:mutable true")
        self.value_role = np.repeat(np.arange(self.n_roles), np.diff(offsets)).astype(np.int64)
        self._value_lookup: list[dict[str, int]] = []
        for i, r in enumerate(self.roles):
            table: dict[str, int] = {}
            for j, v in enumerate(r.values):
                table[normalise(v)] = offsets[i] + j
            for j, v in enumerate(r.values):      # labels and synonyms never shadow a value name
                for alt in (r.labels.get(v, ""), *r.synonyms.get(v, ())):
                    if alt:
                        table.setdefault(normalise(alt), offsets[i] + j)
            self._value_lookup.append(table)

    def _domain_role(self, role: str) -> str:
        try:
            return self.roles[self.role_id(role)].name
        except UnknownRoleError as e:
            raise SchemaError(f"the schema's domain names a role it does not have: {e}") from None

    # ---- lookup -------------------------------------------------------------------------------
    def role_id(self, role: str) -> int:
        """Index of a role given its name, raw-data name or synonym."""
        i = self._role_lookup.get(normalise(role)) if isinstance(role, str) else None
        if i is None:
            raise UnknownRoleError(role, self.role_names, self.name)
        return i

    def role(self, role: str | int) -> Role:
        """The :class:`Role` of a name or index."""
        return self.roles[role if isinstance(role, (int, np.integer)) else self.role_id(role)]

    def role_slice(self, role: str | int) -> slice:
        """The global value ids of a role, as a slice."""
        i = role if isinstance(role, (int, np.integer)) else self.role_id(role)
        return slice(self._offsets[i], self._offsets[i + 1])

    def value_id(self, role: str | int, value: str) -> int:
        """Global id of a value of a role; accepts labels and synonyms (``soaked`` -> ``wet``)."""
        i = role if isinstance(role, (int, np.integer)) else self.role_id(role)
        gid = self._value_lookup[i].get(normalise(value))
        if gid is None:
            raise UnknownValueError(self.roles[i].name, value, self.roles[i].values)
        return gid

    def canonical(self, role: str, value: str) -> tuple[str, str]:
        """The schema's own (role, value) names for a possibly aliased pair."""
        return self.value_name(self.value_id(role, value))

    def value_name(self, gid: int) -> tuple[str, str]:
        """(role, value) of a global value id."""
        r = int(self.value_role[gid])
        return self.roles[r].name, self.roles[r].values[gid - self._offsets[r]]

    def value_iri(self, gid: int) -> str:
        return ns.value_iri(*self.value_name(gid))

    @cached_property
    def value_names(self) -> list[tuple[str, str]]:
        return [self.value_name(g) for g in range(self.n_values)]

    @cached_property
    def iri_to_id(self) -> dict[str, int]:
        """Value IRI -> global id (used when reading observations back from RDF)."""
        return {ns.value_iri(r, v): g for g, (r, v) in enumerate(self.value_names)}

    def encode_pairs(self, pairs: Iterable[tuple[str, str]]) -> np.ndarray:
        """Sorted unique global value ids of (role, value) pairs; duplicates collapse."""
        return np.unique(np.array([self.value_id(r, v) for r, v in pairs], dtype=np.int64))

    # ---- identity ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready description; ``Schema.from_dict`` reads it back."""
        out = []
        for r in self.roles:
            d: dict = {"name": r.name, "values": list(r.values), "multi_valued": r.multi_valued,
                       "mutable": r.mutable, "level": r.level}
            if r.aliases:
                d["aliases"] = list(r.aliases)
            if r.synonyms:
                d["synonyms"] = {k: list(v) for k, v in r.synonyms.items()}
            if r.labels:
                d["labels"] = dict(r.labels)
            if r.bins:
                d["bins"] = {"method": r.bins.method, "edges": list(r.bins.edges),
                             "quantiles": list(r.bins.quantiles), "unit": r.bins.unit}
            out.append(d)
        return {"name": self.name, "roles": out, "domain": self.domain.to_dict()}

    @property
    def fingerprint(self) -> str:
        """Hash of the roles and values in order: a model is valid only for the same fingerprint."""
        core = [[r.name, list(r.values), r.multi_valued] for r in self.roles]
        return hashlib.sha256(json.dumps(core).encode()).hexdigest()[:16]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Schema) and other.fingerprint == self.fingerprint

    def __hash__(self) -> int:
        return hash(self.fingerprint)

    def __repr__(self) -> str:
        return f"Schema({self.name!r}, {self.n_roles} roles, {self.n_values} values)"

    def describe(self) -> str:
        """One line per role: name, value count, flags."""
        lines = [f"schema {self.name!r}: {self.n_roles} roles, {self.n_values} values"]
        for r in self.roles:
            flags = ", ".join(f for f, on in (("multi-valued", r.multi_valued), ("mutable", r.mutable)) if on)
            shown = ", ".join(r.values[:6]) + (", ..." if len(r.values) > 6 else "")
            lines.append(f"  {r.name:<18} {len(r.values):>4} values{f' ({flags})' if flags else ''}: {shown}")
        return "\n".join(lines)

    # ---- constructors --------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict) -> "Schema":
        try:
            roles = []
            for d in data["roles"]:
                b = d.get("bins")
                roles.append(Role(
                    name=d["name"], values=tuple(d["values"]),
                    multi_valued=bool(d.get("multi_valued", False)), mutable=bool(d.get("mutable", False)),
                    level=d.get("level", "object"), aliases=tuple(d.get("aliases", ())),
                    synonyms={k: tuple(v) for k, v in d.get("synonyms", {}).items()},
                    labels=dict(d.get("labels", {})),
                    bins=Bins(b.get("method", "fixed"), tuple(b.get("edges", ())),
                              tuple(b.get("quantiles", (33.0, 66.0))), b.get("unit", "")) if b else None))
        except (KeyError, TypeError) as e:
            raise SchemaError(f"malformed schema JSON: missing or wrong field {e}") from None
        name = data.get("name", "custom")
        if "domain" in data:
            return cls(roles, name=name, domain=Domain.from_dict(data["domain"]))
        schema = cls(roles, name=name)
        if name in BUILTIN and schema == _builtin(name):    # written before schemas declared domains
            return _builtin(name)
        return schema

    @classmethod
    def from_turtle(cls, path: str | Path) -> "Schema":
        """Read a schema file shaped like ``ontology/link.ttl`` (lk:Schema with an lk:roles list)."""
        import rdflib
        from rdflib.collection import Collection

        g = rdflib.Graph()
        try:
            g.parse(str(path), format="turtle")
        except Exception as e:  # rdflib raises many parser exception types
            raise SchemaError(f"cannot parse schema file {path}: {e}") from None
        LK, SKOS, RDFS = rdflib.Namespace(ns.LK), rdflib.Namespace(ns.SKOS), rdflib.Namespace(ns.RDFS)
        schemas = list(g.subjects(rdflib.RDF.type, LK.Schema))
        if len(schemas) != 1:
            raise SchemaError(f"{path}: expected exactly one lk:Schema, found {len(schemas)}")
        node = schemas[0]
        name = str(g.value(node, RDFS.label) or Path(path).stem)
        role_list = g.value(node, LK.roles)
        if role_list is None:
            raise SchemaError(f"{path}: the lk:Schema has no lk:roles list")

        def flag(s, p) -> bool:
            v = g.value(s, p)
            return bool(v.toPython()) if v is not None else False

        def text(s, p, default=""):
            v = g.value(s, p)
            return str(v) if v is not None else default

        def numbers(s, p) -> tuple[float, ...]:
            return tuple(float(x) for x in text(s, p).split())

        roles, role_nodes = [], {}
        for rnode in Collection(g, role_list):
            rname = text(rnode, RDFS.label) or str(rnode).rsplit("#", 1)[-1]
            vlist = g.value(rnode, LK["values"])
            if vlist is None:
                raise SchemaError(f"{path}: role {rname!r} has no lk:values list")
            values, labels, synonyms = [], {}, {}
            for vnode in Collection(g, vlist):
                v = str(vnode).rstrip("/").rsplit("/", 1)[-1]
                values.append(v)
                pref = g.value(vnode, SKOS.prefLabel)
                if pref is not None and str(pref) != v:
                    labels[v] = str(pref)
                alts = sorted(str(a) for a in g.objects(vnode, SKOS.altLabel))
                if alts:
                    synonyms[v] = tuple(alts)
            aliases = sorted({str(a) for a in g.objects(rnode, LK.rawName)} |
                             {str(a) for a in g.objects(rnode, SKOS.altLabel)})
            method = g.value(rnode, LK.binMethod)
            bins = Bins(str(method), numbers(rnode, LK.binEdges), numbers(rnode, LK.binQuantiles) or (33.0, 66.0),
                        text(rnode, LK.unit)) if method is not None else None
            roles.append(Role(rname, tuple(values), flag(rnode, LK.multiValued), flag(rnode, LK.mutable),
                              text(rnode, LK.level, "object"), labels, synonyms, tuple(aliases), bins))
            role_nodes[rnode] = rname
        return cls(roles, name=name, domain=domain_from_graph(g, node, role_nodes))

    @classmethod
    def infer(cls, pair_lists: Iterable[Iterable[tuple[str, str]]], name: str = "inferred") -> "Schema":
        """Build a schema from data: roles and values in order of appearance; a role is
        multi-valued when some observation holds it with two different values."""
        values: dict[str, dict[str, None]] = {}
        multi: set[str] = set()
        for pairs in pair_lists:
            seen: dict[str, str] = {}
            for r, v in pairs:
                values.setdefault(r, {}).setdefault(v, None)
                if r in seen and seen[r] != v:
                    multi.add(r)
                seen[r] = v
        if not values:
            raise SchemaError("cannot infer a schema from no observations")
        return cls([Role(r, tuple(vs), r in multi) for r, vs in values.items()], name=name)


def load_schema(spec: "str | Path | Schema" = "link") -> Schema:
    """A schema from a choice: ``"link"`` (built-in), a Turtle file, a JSON file, or a Schema.

    ``"infer"`` needs data and is handled by the callers that have it (``Schema.infer``).
    """
    if isinstance(spec, Schema):
        return spec
    key = str(spec)
    if key in BUILTIN:
        return _builtin(key)
    if key == "infer":
        raise SchemaError("--schema infer needs the data files; use Schema.infer(observations)")
    path = Path(key)
    if not path.exists():
        raise SchemaError(f"unknown schema {key!r}: not a built-in ({', '.join(BUILTIN)}) and no such file")
    if path.suffix.lower() == ".json":
        try:
            return Schema.from_dict(json.loads(path.read_text()))
        except json.JSONDecodeError as e:
            raise SchemaError(f"schema file {path} is not valid JSON: {e}") from None
    return Schema.from_turtle(path)


_CACHE: dict[str, Schema] = {}


def _builtin(key: str) -> Schema:
    """Built-in schemas are parsed once per process (parsing Turtle takes ~0.1 s)."""
    if key not in _CACHE:
        _CACHE[key] = Schema.from_turtle(BUILTIN[key])
    return _CACHE[key]
