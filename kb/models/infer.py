"""Write-back: answer many objects and store the answers as uncertain facts with PROV-O provenance.

``kb.infer(objects, roles, reasoner)`` takes each object's current state (its latest observation),
asks the reasoner for every role the observation does not hold (an observed fact always wins:
observed roles are never predicted), in batches, and writes each answer as ``lk:Prediction`` nodes
in the predicted graph (never read as training data: :meth:`KnowledgeBase.dataset` reads only the
observed graph). Provenance, one run node per answered observation::

    <urn:linkkb:run:link-ar-..> a prov:Activity, lk:Run ;
        lk:reasoner "link-ar" ; lk:reasonerVersion "0.1.0" ;
        lk:modelHash "<sha256 of weights.safetensors>" ;     # linkkb.reasoners.base.model_hash
        prov:used <the observation> ; lk:known val:class/cup, ... ;   # the evidence
        prov:startedAtTime "..."^^xsd:dateTime .
    each prediction: lk:about <obs> ; lk:role ; lk:value ; lk:probability ; lk:rank ;
        prov:wasGeneratedBy <run> ; prov:generatedAtTime .

Running it again replaces that reasoner's earlier predictions for the same object and role (about
any observation of the object): the new facts are written first, then the old ones deleted, so a
failure never leaves the object with neither.

:func:`current` reads one object's role back the way a planner should: the observed value when the
latest observation has one, otherwise the latest predictions.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import Any, Sequence

from linkkb.ontology import Distribution, Query, QueryError
from linkkb.ontology import namespaces as ns
from linkkb.ontology.numbers import int_arg

from linkkb.arguments import iterable_arg
from linkkb.facts.core import Facts
from linkkb.facts.rdf import Run, new_iri, now, object_iri
from linkkb.ontology.namespaces import XSD_DATETIME
from linkkb.facts.reading import observations
from linkkb.models.cache import ModelCache
from linkkb.store.base import nt_iri, nt_literal

PROV_STARTED = ns.PROV + "startedAtTime"


@dataclass
class InferReport:
    """What :func:`infer` did: answers written, roles skipped because observed, runs made."""

    reasoner: str
    model_hash: str
    written: int = 0                  # (observation, role) answers written
    predictions: int = 0              # lk:Prediction nodes written
    replaced: int = 0                 # older prediction nodes removed
    skipped_observed: int = 0         # (object, role) pairs not predicted because observed
    runs: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        return (f"{self.reasoner} ({self.model_hash[:12]}): {self.written} answers, {self.predictions} predictions "
                f"written, {self.replaced} older ones replaced, {self.skipped_observed} observed roles kept")


def infer(facts: Facts, models: ModelCache, objects: Sequence[object] | None = None, roles: "str | Sequence[str] | None" = None,
          reasoner: "str | Any | None" = None, top_k: int | None = 5, batch_size: int = 512,
          progress: bool = False) -> InferReport:
    """Answer ``roles`` (None: the schema's ``domain.infer_roles``) for ``objects`` (ids; None: every
    object) and write the answers back."""
    if roles is None:
        roles = facts.schema.domain.infer_roles
        if not roles:
            raise QueryError(f"schema {facts.schema.name!r} declares no default roles to infer (lk:inferRoles); "
                             f"name them, e.g. roles=[{facts.schema.role_names[-1]!r}]")
    batch_size = int_arg(batch_size, "infer's batch_size", 1, error=QueryError)
    if top_k is not None:
        top_k = int_arg(top_k, "infer's top_k", 1, error=QueryError)
    roles = [roles] if isinstance(roles, str) else list(iterable_arg(roles, "infer's roles", "role names", QueryError))
    if not roles:
        raise QueryError("infer needs at least one role to predict")
    role_names = [facts.schema.role(r).name for r in roles]
    model = models.resolve(reasoner)
    mhash = models.hash(model)
    current = observations(facts, latest=True)
    if objects is not None:
        wanted = [str(o) for o in iterable_arg(objects, "infer's objects", "object ids", QueryError)]
        have = {o.object_id: o for o in current}
        missing = [o for o in wanted if o not in have]
        if missing:
            raise QueryError(f"no observation of object(s) {', '.join(map(repr, missing[:5]))} in this KB")
        current = [have[o] for o in dict.fromkeys(wanted)]
    report = InferReport(model.name, mhash)
    jobs: list[tuple[Any, str]] = []          # (observation, role)
    for o in current:
        held = {r for r, _ in o.pairs}
        for r in role_names:
            if r in held:
                report.skipped_observed += 1
            else:
                jobs.append((o, r))
    stamp = now()
    lines: list[str] = []
    runs: dict[str, Run] = {}
    batches = range(0, len(jobs), batch_size)
    if progress and len(jobs) > batch_size:
        from tqdm import tqdm

        batches = tqdm(batches, desc=f"infer {model.name}", unit="batch", file=sys.stderr, leave=False)
    encoder = facts.encoder
    for start in batches:
        chunk = jobs[start:start + batch_size]
        queries = [Query.make(list(o.pairs), r) for o, r in chunk]
        answers: list[Distribution] = models.answer(model, queries, top_k)
        for (o, _), dist in zip(chunk, answers):
            run = runs.get(o.iri)
            if run is None:
                evidence = tuple(encoder.value_iris[facts.value_id(r, v)] for r, v in o.pairs)
                run = runs[o.iri] = Run(new_iri(ns.RUN_PREFIX + model.name + "-"), label=f"{model.name} infer",
                                        reasoner=model.name, version=model.version, model_hash=mhash,
                                        evidence=evidence)
                g = nt_iri(ns.PREDICTED_GRAPH)
                lines.extend(run.lines(ns.PREDICTED_GRAPH))
                lines.append(f"{nt_iri(run.iri)} {nt_iri(ns.PROV_USED)} {nt_iri(o.iri)} {g} .\n")
                lines.append(f"{nt_iri(run.iri)} {nt_iri(PROV_STARTED)} {nt_literal(stamp, XSD_DATETIME)} {g} .\n")
            for rank, (value, prob) in enumerate(dist.top(len(dist)), 1):
                gid = facts.schema.value_id(dist.roles[0], value)
                lines.extend(encoder.prediction(new_iri(ns.PRED_PREFIX), o.iri, [gid], prob, rank, run.iri, stamp))
                report.predictions += 1
            report.written += 1
    if not jobs:
        return report
    from linkkb.io.ingest import staged_write

    with staged_write(facts):          # the new predictions and the removal of those they replace: one commit
        facts.store.add_nquads(lines)
        report.runs = [r.iri for r in runs.values()]
        report.replaced = _drop_older(facts, model.name, {(o.object_id, r) for o, r in jobs}, set(report.runs))
    return report


def _drop_older(facts: Facts, reasoner: str, pairs: set[tuple[str, str]], keep_runs: set[str]) -> int:
    """Delete this reasoner's predictions for (object, role) pairs that were not made by ``keep_runs``."""
    if not pairs:
        return 0
    g = ns.PREDICTED_GRAPH
    before = _count_predictions(facts)
    by_role: dict[str, list[str]] = {}
    for obj, role in pairs:
        by_role.setdefault(role, []).append(obj)
    for role, objs in by_role.items():
        for s in range(0, len(objs), 2000):
            values = " ".join(f"<{object_iri(o)}>" for o in objs[s:s + 2000])
            facts.store.update(f"""
                DELETE {{ GRAPH <{g}> {{ ?p ?x ?y }} }}
                WHERE {{
                  VALUES ?obj {{ {values} }}
                  GRAPH <{ns.OBSERVED_GRAPH}> {{ ?obs lk:ofObject ?obj }}
                  GRAPH <{g}> {{ ?p a lk:Prediction ; lk:about ?obs ; lk:role <{ns.role_iri(role)}> ;
                                    prov:wasGeneratedBy ?run .
                                 ?run lk:reasoner "{reasoner}" .
                                 ?p ?x ?y }}
                  FILTER (?run NOT IN ({", ".join(f"<{r}>" for r in keep_runs) or "<urn:none>"}))
                }}""")
    # runs left without predictions go too
    facts.store.update(f"""
        DELETE {{ GRAPH <{g}> {{ ?run ?x ?y }} }}
        WHERE {{ GRAPH <{g}> {{ ?run a lk:Run ; lk:reasoner "{reasoner}" ; ?x ?y .
                 FILTER NOT EXISTS {{ ?p prov:wasGeneratedBy ?run }} }} }}""")
    return before - _count_predictions(facts)


def _count_predictions(facts: Facts) -> int:
    rows = facts.store.query(f"SELECT (COUNT(?p) AS ?n) WHERE {{ GRAPH <{ns.PREDICTED_GRAPH}> {{ ?p a lk:Prediction }} }}")
    return int(rows[0]["n"] or 0)


@dataclass(frozen=True)
class Current:
    """An object's role as a planner should read it: observed values win over predictions."""

    object_id: str
    role: str
    source: str                       # "observed" | "predicted" | "unknown"
    values: tuple[tuple[str, float], ...]
    reasoner: str = ""


def current(facts: Facts, object_id: object, role: str, reasoner: str | None = None) -> Current:
    """The observed value(s) of ``role`` in the object's latest observation, else the latest
    predictions for it (of ``reasoner`` when given), else ``source="unknown"``."""
    role = facts.schema.role(role).name
    obs = observations(facts, object_id, latest=True)
    if not obs:
        raise QueryError(f"no observation of object {object_id!r}")
    held = obs[0].values(role)
    if held:
        return Current(str(object_id), role, "observed", tuple((v, 1.0) for v in held))
    where = f'?run lk:reasoner "{reasoner}" .' if reasoner else ""
    rows = facts.store.query(f"""
        SELECT ?value ?prob ?rank ?t ?r WHERE {{
          GRAPH <{ns.OBSERVED_GRAPH}> {{ ?obs lk:ofObject <{object_iri(object_id)}> }}
          GRAPH <{ns.PREDICTED_GRAPH}> {{ ?p lk:about ?obs ; lk:role <{ns.role_iri(role)}> ; lk:value ?value ;
              lk:probability ?prob ; lk:rank ?rank ; prov:generatedAtTime ?t ; prov:wasGeneratedBy ?run .
              ?run lk:reasoner ?r . {where} }} }}""")
    if not rows:
        return Current(str(object_id), role, "unknown", ())
    latest = max(str(r["t"]) for r in rows)
    rows = sorted((r for r in rows if str(r["t"]) == latest), key=lambda r: r["rank"])
    values = tuple((facts.schema.value_name(facts.encoder.iri_to_id[str(r["value"])])[1], float(r["prob"])) for r in rows)
    return Current(str(object_id), role, "predicted", values, str(rows[0]["r"]))
