"""What a schema declares about its domain: where objects are, what a search looks for, which roles
``infer`` predicts by default, and how the language adapter reads words of several roles.

Why: the generic code (the KB, the reasoners' evaluation, the planner, the language adapter) must not
know that a household has rooms and locations, or a warehouse aisles and bins. A schema file says so
with annotations on its ``lk:Schema`` node and its roles (``ontology/link.ttl``)::

    <schema> lk:placeRoles ( lk:room lk:location ) ;     # outermost first: a room contains locations
        lk:searchTargets ( lk:room lk:location ) ;       # what object search ranks (default: places)
        lk:inferRoles ( lk:room lk:location ) ;          # what infer predicts (default: places)
        lk:rolePriority ( lk:class lk:material ... ) .   # word of several roles -> the first listed
    lk:weight lk:question "how heavy" , "weigh" .        # question phrases that ask for a role

A schema without annotations (an inferred one, a generated world) has no place roles; its role
priority is the schema's role order and its question phrases are ``what <role>`` / ``which <role>``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping

from . import namespaces as ns
from .errors import SchemaError


@dataclass(frozen=True)
class Domain:
    """The domain part of a schema: role names only (canonical names of the schema's roles)."""

    place_roles: tuple[str, ...] = ()
    search_targets: tuple[str, ...] = ()
    infer_roles: tuple[str, ...] = ()
    role_priority: tuple[str, ...] = ()
    questions: tuple[tuple[str, str], ...] = field(default=())      # (phrase, role), in file order

    # ---- reading the structure ------------------------------------------------------------------
    @property
    def place(self) -> str:
        """The finest place role (where an object is found: ``location`` in a household)."""
        if not self.place_roles:
            raise SchemaError("this schema declares no place roles (lk:placeRoles on its lk:Schema)")
        return self.place_roles[-1]

    def container(self, role: str) -> str | None:
        """The place role that contains ``role`` (``room`` for ``location``); None for the outermost
        place role or a role that is not a place."""
        if role not in self.place_roles:
            return None
        i = self.place_roles.index(role)
        return self.place_roles[i - 1] if i > 0 else None

    def is_place(self, role: str) -> bool:
        return role in self.place_roles

    # ---- building ---------------------------------------------------------------------------------
    def resolved(self, canonical: Callable[[str], str], role_order: Iterable[str]) -> "Domain":
        """This domain with canonical role names, duplicates refused, and defaults filled in:
        search and infer roles default to the place roles, the role priority lists the declared roles
        first and then the others in schema order. ``canonical`` maps a name to its role's name and
        raises for an unknown one."""
        def names(field_name: str, given: Iterable[str]) -> tuple[str, ...]:
            out = tuple(canonical(r) for r in given)
            if len(set(out)) != len(out):
                raise SchemaError(f"the schema's {field_name} lists a role twice: {', '.join(out)}")
            return out

        places = names("lk:placeRoles", self.place_roles)
        search = names("lk:searchTargets", self.search_targets) or places
        infer = names("lk:inferRoles", self.infer_roles) or places
        declared = names("lk:rolePriority", self.role_priority)
        priority = declared + tuple(r for r in role_order if r not in declared)
        questions = tuple((phrase, canonical(role)) for phrase, role in self.questions)
        return Domain(places, search, infer, priority, questions)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"place_roles": list(self.place_roles), "search_targets": list(self.search_targets),
                               "infer_roles": list(self.infer_roles), "role_priority": list(self.role_priority)}
        if self.questions:
            out["questions"] = [list(q) for q in self.questions]
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Domain":
        try:
            return cls(tuple(data.get("place_roles", ())), tuple(data.get("search_targets", ())),
                       tuple(data.get("infer_roles", ())), tuple(data.get("role_priority", ())),
                       tuple((str(p), str(r)) for p, r in data.get("questions", ())))
        except (TypeError, ValueError, AttributeError) as e:
            raise SchemaError(f"malformed schema JSON: the domain part is wrong ({e})") from None


def domain_from_graph(g: Any, node: Any, role_nodes: Mapping[Any, str]) -> Domain:
    """The :class:`Domain` declared in an rdflib graph on schema ``node``; ``role_nodes`` maps each role
    node of the schema to its role name."""
    import rdflib
    from rdflib.collection import Collection

    LK = rdflib.Namespace(ns.LK)

    def role_list(p: Any) -> tuple[str, ...]:
        head = g.value(node, p)
        if head is None:
            return ()
        out = []
        for r in Collection(g, head):
            if r not in role_nodes:
                raise SchemaError(f"the schema's lk:{str(p).rsplit('#', 1)[-1]} names {r}, which is not one "
                                  f"of its lk:roles")
            out.append(role_nodes[r])
        return tuple(out)

    questions = tuple((str(q), name) for rnode, name in role_nodes.items()
                      for q in sorted(g.objects(rnode, LK.question), key=str))
    return Domain(role_list(LK.placeRoles), role_list(LK.searchTargets), role_list(LK.inferRoles),
                  role_list(LK.rolePriority), questions)
