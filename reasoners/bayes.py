"""``bayes``: the exact posterior of the built-in household world or of a generated world, the ceiling
no learned reasoner beats.

Which network: the household world under the LINK schema; otherwise the generated world named by
the config ``world`` (a spec such as ``{"seed": 7}`` or ``{"seed": 7, "n_classes": 5}``; with
``"family": "products"`` a product world) or, without it, by the schema's name (``world-7``, as
:attr:`linkkb.ontology.generators.family.World.schema` names it; ``products-7`` for a product world of
:mod:`linkkb.ontology.generators.products`). The generated worlds' inference is in
:mod:`linkkb.reasoners.bayes_worlds` and :mod:`linkkb.reasoners.bayes_products`; what follows is the
household world's.

Why: the household world is drawn from a known Bayesian network (``linkkb.ontology.generators.household``), so the
best possible answer to any query is that network's posterior. A learned reasoner is judged by how
close it comes to this reasoner's MRR.

How: the network factorises, given the class C, into an object part with hub (C, material M, size bin S)
and an instance part with hub (C, activity A, room R); every other variable is a child of one hub. The
answer is for a situated instance of a NEW object (as in an object-level test split): the continuous
readings are marginalised (P(price bin | C, M) from the log-normal and the schema's fixed bin
edges). For each query the log-likelihood of the known values is one matrix product of the known
one-hot matrix with per-value log-factor tables over each hub, the hubs are combined through C, and
the target's probability is the posterior-weighted factor table. A multi-valued role is a set of
independent Bernoullis conditioned on being non-empty, so knowing values K of it multiplies the
likelihood by prod_K p / P(non-empty), and a multi-valued target ranks a value v by
P(v present, K present, other evidence); known values are not candidates. A missing role (fullness of
a non-container) is simply not evidence.

The bin edges are the schema's (``lk:binEdges`` in ``ontology/link.ttl``: the shipped world's
percentile edges). Data generated with another seed cut its bins at its own percentiles; give this
reasoner a schema with those edges to stay exact for it.

``python -m linkkb.reasoners.bayes`` prints the ceiling: missing-one test MRR per role, seeds 0-4,
next to class-only co-occurrence.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from linkkb.ontology import Dataset, QueryBatch, ReasonerError, Schema, load_schema
from linkkb.ontology.generators.household import HouseholdWorld

from . import cards
from .base import Reasoner, normalise_rows

LOG_FLOOR = 1e-300          # log(0) is represented by log(1e-300) so matrix products stay finite
CHUNK = 2048                # queries per vectorised block


def _log(p: np.ndarray) -> np.ndarray:
    return np.log(np.maximum(p, LOG_FLOOR))


class Bayes(Reasoner):
    """Exact posterior of the household world's Bayesian network (needs the LINK schema)."""

    card = cards.BAYES
    exact_joint = True
    applies_to = ("household", "world-*", "warehouse*", "products-*")

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        self.posterior = None
        spec = self.config["world"]
        if spec is None and schema.fingerprint == load_schema("link").fingerprint:
            self.world = HouseholdWorld(int(self.config["param_seed"]), schema)
            self._build()
            return
        from linkkb.ontology.generators.family import generate_world
        from linkkb.ontology.generators.named import DOMAIN_WORLDS, world_for_schema
        from linkkb.ontology.generators.products import generate_products, products_from_schema_name

        from .bayes_worlds import WorldPosterior

        if (spec is None and schema.name.startswith("products-")) or (spec or {}).get("family") == "products":
            spec = dict(spec or {})
            world = (generate_products(int(spec.pop("seed")), **{k: v for k, v in spec.items() if k != "family"})
                     if "seed" in spec else products_from_schema_name(schema.name))
            if world is None:
                raise ReasonerError(f"bayes: schema {schema.name!r} names no product world")
            from .bayes_products import ProductPosterior

            self.world = world
            self.posterior = ProductPosterior(world, schema)
            return
        if spec is not None:
            spec = dict(spec)
            world = generate_world(int(spec.pop("seed")), **spec)
        else:
            world = world_for_schema(schema.name, int(self.config["param_seed"]))
        if world is None:
            raise ReasonerError("bayes answers only for the household world (LINK schema), a shipped domain "
                                f"world ({', '.join(DOMAIN_WORLDS)}) or a generated world (schema named "
                                f"world-<seed>, or config world={{'seed': ...}}); schema {schema.name!r} is none")
        self.world = world
        self.posterior = WorldPosterior(world, schema)

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {"param_seed": 0, "world": None}

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False) -> "Bayes":
        """Nothing to learn: the network is known. Checks the data's schema."""
        if train.schema.fingerprint != self.schema.fingerprint:
            raise ReasonerError("bayes: the training data uses another schema than the reasoner")
        self.fit_info = {"n_train": len(train), "note": "exact posterior; nothing learned"}
        return self

    # ---- tables -----------------------------------------------------------------------------------
    def _build(self) -> None:
        """Per-value log-factor tables over the object hub (c, m, size bin) and the instance hub (c, a, r)
        (the household world's tables: :mod:`linkkb.ontology.generators.household_factors`)."""
        from linkkb.ontology.generators.household_factors import hub_factors

        w, s = self.world, self.schema
        f = hub_factors(w, self._edges)
        self.shape_o, self.shape_i = f.shape_o, f.shape_i
        ho, hi = int(np.prod(f.shape_o)), int(np.prod(f.shape_i))
        fo = np.zeros((s.n_values, ho))          # factor (probability) of each value, object hub
        fi = np.zeros((s.n_values, hi))
        self.is_obj = np.zeros(s.n_values, dtype=bool)
        for role, table in f.obj.items():
            sl = s.role_slice(role)
            fo[sl] = np.reshape(table, (sl.stop - sl.start, ho))
            self.is_obj[sl] = True
        for role, table in f.inst.items():
            sl = s.role_slice(role)
            fi[sl] = np.reshape(table, (sl.stop - sl.start, hi))
        self.f_obj, self.f_inst = fo, fi
        self.lt_obj, self.lt_inst = _log(fo), _log(fi)
        self.lt_obj[~self.is_obj] = 0.0
        self.lt_inst[self.is_obj] = 0.0
        zero_o, zero_i = np.zeros((1, ho)), np.zeros((1, hi))           # the row PAD points at
        self.lt_obj, self.lt_inst = np.vstack([self.lt_obj, zero_o]), np.vstack([self.lt_inst, zero_i])
        # multi-valued roles: P(non-empty | hub) and its log, one row per role
        self.multi_ids = np.array([s.role_id(r) for r in f.multi_roles])
        self.nonempty = np.stack([1.0 - np.prod(1.0 - fo[s.role_slice(r)], axis=0) for r in f.multi_roles])
        self.log_prior_obj = (_log(w.p_material)[:, :, None] + _log(f.p_size)[:, None, :]).reshape(-1)
        self.log_prior_inst = (_log(w.p_activity)[:, :, None] + _log(w.p_room)).reshape(-1)
        self.log_p_class = _log(w.p_class)

    def _edges(self, role: str) -> tuple[float, ...]:
        bins = self.schema.role(role).bins
        if bins is None or len(bins.edges) != 2:
            raise ReasonerError(f"bayes: the schema has no bin edges for {role!r}")
        return bins.edges

    # ---- answering -------------------------------------------------------------------------------
    def predict(self, queries: QueryBatch) -> np.ndarray:
        """Exact posterior over each query's target role given its known values (rows sum to 1)."""
        if self.posterior is not None:
            return normalise_rows(self.posterior.predict(queries), queries, self.schema)
        out = np.zeros((len(queries), self.schema.n_values))
        for start in range(0, len(queries), CHUNK):
            out[start:start + CHUNK] = self._predict_chunk(queries.slice(start, start + CHUNK))
        return normalise_rows(out, queries, self.schema)

    def _predict_chunk(self, batch: QueryBatch) -> np.ndarray:
        s, n = self.schema, len(batch)
        ids = np.where(batch.known >= 0, batch.known, s.n_values)      # PAD -> an all-zero row
        known = np.zeros((n, s.n_values + 1))
        np.put_along_axis(known, ids, 1.0, axis=1)
        role_of = np.append(s.value_role, -1)[ids]
        has_multi = np.stack([(role_of == r).any(1) for r in self.multi_ids], axis=1)
        # log P(hub, knowns of that part) for both hubs: one matrix product each
        j_obj = self.log_prior_obj + known @ self.lt_obj - has_multi @ _log(self.nonempty)
        j_inst = self.log_prior_inst + known @ self.lt_inst
        nc = self.shape_o[0]
        scores = np.zeros((n, s.n_values))
        for t in np.unique(batch.target):
            q = np.flatnonzero(batch.target == t)
            sl = s.role_slice(int(t))
            obj = bool(self.is_obj[sl.start])
            joint, other = (j_obj[q], j_inst[q]) if obj else (j_inst[q], j_obj[q])
            # the other part enters only through the class: log sum over its hub, per class
            evidence = self.log_p_class + _logsumexp(other.reshape(len(q), nc, -1))
            logw = (joint.reshape(len(q), nc, -1) + evidence[:, :, None]).reshape(len(q), -1)
            weight = np.exp(logw - logw.max(1, keepdims=True))           # P(hub | all knowns) * const
            table = (self.f_obj if obj else self.f_inst)[sl].T           # P(target value | hub)
            if int(t) in self.multi_ids:
                k = int(np.flatnonzero(self.multi_ids == t)[0])
                # no value of the role known: P(v present | hub) = p_v / P(non-empty); else p_v
                empty = ~has_multi[q, k]
                weight[empty] /= self.nonempty[k]
            scores[q, sl] = weight @ table
        return scores


def _logsumexp(x: np.ndarray) -> np.ndarray:
    m = x.max(-1)
    return m + np.log(np.exp(x - m[..., None]).sum(-1))


# ---- the ceiling report: python -m linkkb.reasoners.bayes ----------------------------------------
def class_only_scores(train: Dataset, batch: QueryBatch) -> np.ndarray:
    """Class-only co-occurrence P(value | class) over ``train`` (the ``cooccur`` reasoner); the
    yardstick the n-ary evidence must clearly beat."""
    from .simple import CoOccur

    return CoOccur(train.schema).fit(train).predict(batch)


def ceiling_report(seeds: "range | list[int]" = range(5)) -> dict[str, dict[str, float]]:
    """Missing-one test MRR of bayes and of class-only, overall and per role, pooled over the
    object-level splits ``Dataset.split(seed)`` of the shipped world."""
    from linkkb.ontology.generators.household import load_observations

    from .metrics import candidate_mask, missing_one, realistic_rank, summarise

    schema = load_schema("link")
    data = Dataset.from_observations(schema, load_observations(), name="household")
    model = Bayes(schema)
    ranks: dict[str, list[np.ndarray]] = {"bayes": [], "class_only": []}
    targets = []
    for seed in seeds:
        train, _, test = data.split(seed)
        batch, true, _ = missing_one(test)
        mask = candidate_mask(schema, batch)
        ranks["bayes"].append(realistic_rank(model.predict(batch), true, mask))
        ranks["class_only"].append(realistic_rank(class_only_scores(train, batch), true, mask))
        targets.append(batch.target)
    target = np.concatenate(targets)
    out: dict[str, dict[str, float]] = {}
    for name, parts in ranks.items():
        r = np.concatenate(parts)
        out[name] = {"overall": summarise(r)["mrr"],
                     **{role: summarise(r[target == i])["mrr"] for i, role in enumerate(schema.role_names)}}
    return out


def main() -> int:
    """Print the ceiling table (bayes vs class-only missing-one test MRR, seeds 0-4)."""
    import time

    start = time.perf_counter()
    report = ceiling_report()
    print(f"{'role':<18} {'bayes':>6} {'class-only':>10}")
    for role in report["bayes"]:
        print(f"{role:<18} {report['bayes'][role]:6.3f} {report['class_only'][role]:10.3f}")
    print(f"(missing-one, test split of Dataset.split(seed) for seeds 0-4; {time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
