"""The plain data types: Observation, Query, Distribution."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Iterable, Iterator, Mapping, Sequence, Union

import numpy as np

from .errors import DataFormatError, QueryError
from .evidence import LIKELIHOOD, SoftEvidence, as_soft

Pair = tuple[str, str]
SoftValue = Mapping[str, float]                       # value -> probability (soft evidence)
KnownSpec = Union[Mapping[str, Union[str, Sequence[str], SoftValue]], Iterable[Pair], str]


@dataclass(frozen=True)
class Observation:
    """One situated observation of an object: a set of (role, value) pairs plus identity and provenance.

    ``time`` is an ISO-8601 timestamp; of several observations of one object the latest is its
    current state. ``source`` names what produced it (a perception run, an import). ``extra``
    holds the triples an RDF file gave the observation beyond the schema (labels, custom
    datatypes, blank nodes), as N-Triples terms ``(subject, predicate, object)`` with an empty
    subject for the observation's own node, so an import keeps them and an export gives them back.
    """

    pairs: tuple[Pair, ...]
    object_id: str | None = None
    instance_id: str | None = None
    time: str | None = None
    source: str | None = None
    iri: str | None = None
    extra: tuple[tuple[str, str, str], ...] = field(default=(), compare=False)

    @classmethod
    def make(cls, pairs: KnownSpec, object_id: object = None, instance_id: object = None,
             time: str | None = None, source: str | None = None, iri: str | None = None) -> "Observation":
        """Build from a dict (``{"color": ["red", "blue"]}``), a pair list or ``"class=cup color=red"``."""
        return cls(tuple(_pairs(pairs)), None if object_id is None else str(object_id),
                   None if instance_id is None else str(instance_id), time, source, iri)

    def values(self, role: str) -> list[str]:
        """The values this observation holds for a role (several for a multi-valued role)."""
        return [v for r, v in self.pairs if r == role]

    def as_dict(self) -> dict[str, list[str]]:
        out: dict[str, list[str]] = {}
        for r, v in self.pairs:
            out.setdefault(r, []).append(v)
        return out


@dataclass(frozen=True)
class Query:
    """Known pairs (any number, any order, roles may repeat) and one or more target roles.

    A known value may be soft (see :mod:`linkkb.ontology.evidence`): a belief (Jeffrey's rule;
    a plain dict ``{"material": {"glass": 0.7, "plastic": 0.3}}`` is one), answered by mixing the
    answers for each alternative weighted by its probability, or a likelihood (virtual evidence),
    whose weights the KB first multiplies by P(value | other knowns).
    """

    known: tuple[tuple[str, Union[str, SoftEvidence]], ...]
    targets: tuple[str, ...]

    @classmethod
    def make(cls, known: KnownSpec, target: Union[str, Sequence[str]]) -> "Query":
        if isinstance(target, str):
            targets: tuple = (target,)
        elif isinstance(target, (list, tuple)) and all(isinstance(t, str) for t in target):
            targets = tuple(target)
        else:
            raise QueryError(f"the target must be a role name or a list of role names, not {target!r}")
        if not targets:
            raise QueryError("a query needs at least one target role")
        if isinstance(known, Mapping):
            return cls(tuple(_known_items(known.items())), targets)
        if isinstance(known, (list, tuple)) and any(isinstance(x, (list, tuple)) and len(x) == 2 and
                                                    isinstance(x[1], (Mapping, SoftEvidence)) for x in known):
            return cls(tuple(_known_items(known)), targets)     # pairs with soft values: as a dict's
        try:
            return cls(tuple(_pairs(known)), targets)
        except DataFormatError as e:
            raise QueryError(str(e)) from None

    @property
    def target(self) -> str:
        return self.targets[0]

    @property
    def hard(self) -> bool:
        return all(isinstance(v, str) for _, v in self.known)

    @property
    def virtual(self) -> bool:
        """True when some known is a likelihood (virtual evidence: the KB must weight it)."""
        return any(isinstance(v, SoftEvidence) and v.kind == LIKELIHOOD for _, v in self.known)

    def alternatives(self) -> list[tuple[float, tuple[Pair, ...]]]:
        """Hard versions of a query with beliefs (Jeffrey) and their weights (product over soft
        roles). A likelihood needs a reasoner to weight it: the KB expands those."""
        if self.virtual:
            raise QueryError("a query with virtual evidence (a likelihood) has no fixed alternatives; "
                             "the knowledge base weights them by P(value | other knowns)")
        combos: list[tuple[float, tuple[Pair, ...]]] = [(1.0, ())]
        for r, v in self.known:
            options = [(v, 1.0)] if isinstance(v, str) else list(v)
            combos = [(w * p, ps + ((r, x),)) for w, ps in combos for x, p in options if p > 0]
        return combos


@dataclass(frozen=True)
class Distribution:
    """Values of one target role (or tuples of values for several roles), sorted by probability."""

    roles: tuple[str, ...]
    values: tuple
    probs: np.ndarray = field(repr=False)
    reasoner: str = ""

    @classmethod
    def from_scores(cls, roles: Sequence[str], values: Sequence, probs: np.ndarray, reasoner: str = "") -> "Distribution":
        probs = np.asarray(probs, dtype=np.float64)
        order = np.argsort(-probs, kind="stable")
        return cls(tuple(roles), tuple(values[i] for i in order), probs[order], reasoner)

    @property
    def role(self) -> str:
        return self.roles[0] if len(self.roles) == 1 else " x ".join(self.roles)

    def top(self, k: int = 5) -> list[tuple[object, float]]:
        return [(v, float(p)) for v, p in zip(self.values[:k], self.probs[:k])]

    @property
    def best(self) -> object:
        return self.values[0]

    def __getitem__(self, value: object) -> float:
        try:
            return float(self.probs[self.values.index(value)])
        except ValueError:
            raise KeyError(f"{value!r} is not a value of {self.role}") from None

    def __iter__(self) -> Iterator[tuple[object, float]]:
        return iter(self.top(len(self.values)))

    def __len__(self) -> int:
        return len(self.values)

    def as_dict(self) -> dict:
        return {"roles": list(self.roles), "reasoner": self.reasoner,
                "values": [list(v) if isinstance(v, tuple) else v for v in self.values],
                "probs": [float(p) for p in self.probs]}

    def table(self, k: int = 5) -> str:
        """A small text table of the top k values."""
        rows = [(" / ".join(v) if isinstance(v, tuple) else str(v), f"{p:.3f}") for v, p in self.top(k)]
        width = max([len(self.role)] + [len(r[0]) for r in rows])
        lines = [f"{self.role:<{width}}  prob", f"{'-' * width}  -----"]
        lines += [f"{v:<{width}}  {p}" for v, p in rows]
        return "\n".join(lines)


def _known_items(entries: Iterable) -> list:
    """Known (role, value) items of a query given as a dict's items or as pairs: a value is a name,
    a list of names, or soft evidence (a dict value -> probability, or a SoftEvidence)."""
    items: list = []
    for entry in entries:
        if not (isinstance(entry, (list, tuple)) and len(entry) == 2):
            raise QueryError(f"a known pair must be (role, value), not {entry!r}")
        r, v = entry
        if isinstance(v, (Mapping, SoftEvidence)):
            items.append((r, as_soft(v, r)))
        elif isinstance(v, str):
            items.append((r, v))
        elif isinstance(v, (list, tuple, set, frozenset)) and all(isinstance(x, str) for x in v):
            items.extend((r, x) for x in v)
        else:
            raise QueryError(f"the known value of {r!r} must be a string, a list of strings or "
                             f"a dict value -> probability, not {type(v).__name__} {v!r}")
    return items


_PAIR = re.compile(r"\s*([^=\s,]+)\s*=\s*(\"[^\"]*\"|'[^']*'|[^\s,]+)\s*,?")


def parse_pairs(text: str) -> list[Pair]:
    """``"class=cup material=glass room='living room'"`` -> pairs. Commas or spaces separate."""
    pairs, pos = [], 0
    text = text.strip()
    while pos < len(text):
        m = _PAIR.match(text, pos)
        if not m:
            raise QueryError(f"cannot read {text[pos:]!r}: write known pairs as role=value (e.g. class=cup)")
        pairs.append((m.group(1), m.group(2).strip("\"'")))
        pos = m.end()
    return pairs


def _pairs(spec: KnownSpec) -> Iterator[Pair]:
    if isinstance(spec, str):
        yield from parse_pairs(spec)
    elif isinstance(spec, Mapping):
        for r, v in spec.items():
            role = _name(r, "a role")
            if isinstance(v, str):
                yield (role, _name(v, f"the value of {role!r}"))
            elif isinstance(v, (list, tuple, set, frozenset)):
                for x in v:
                    yield (role, _name(x, f"a value of {role!r}"))
            else:
                raise DataFormatError(f"the value of {role!r} must be a string or a list of strings, "
                                      f"not {type(v).__name__} {v!r}")
    elif isinstance(spec, Iterable):
        for item in spec:
            if not (isinstance(item, (tuple, list)) and len(item) == 2):
                raise DataFormatError(f"cannot read {item!r} as a (role, value) pair")
            r, v = item
            yield (_name(r, "a role"), _name(v, f"the value of {r!r}"))
    else:
        raise DataFormatError(f"cannot read {type(spec).__name__} {spec!r} as known pairs: give a dict "
                              "role -> value(s), a list of (role, value) pairs, or 'role=value ...'")


def _name(x: object, what: str) -> str:
    """A role or value name: a non-empty string."""
    if isinstance(x, str) and x.strip():
        return x
    raise DataFormatError(f"{what} must be a non-empty string, not {type(x).__name__} {x!r}")
