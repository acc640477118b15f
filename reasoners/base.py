"""The reasoner interface every built-in and third-party reasoner implements.

A reasoner sees only encoded data (``Dataset``, ``QueryBatch``) and its ``Schema``; it never sees RDF.
``predict`` returns, for each query, probabilities over all value ids of the schema that are zero
outside the query's target role and sum to one over the target role's values (values of a
multi-valued target that are already known are excluded too).

A model folder holds ``config.json`` (reasoner name and version, config, schema and its fingerprint,
training info) and ``weights.safetensors``. Never pickle.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from linkkb.ontology import Dataset, ModelError, QueryBatch, Schema, atomic_write, write_text
from linkkb.ontology.errors import did_you_mean

from .loop_config import check_types

CONFIG_FILE = "config.json"
WEIGHTS_FILE = "weights.safetensors"


class Model:
    """What every kind of reasoner shares: a name, a description, a version, its kind, a config
    checked against ``default_config``, and the model folder format (``state`` / ``load_state`` /
    ``save``). A static reasoner is a :class:`Reasoner`; a temporal one is a
    :class:`linkkb.reasoners.temporal.TemporalReasoner`. Each kind has its own hook (see
    :mod:`linkkb.reasoners.hookspec`), so neither carries methods that only raise."""

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    version: ClassVar[str] = "0.1.0"
    #: "static": a :class:`Reasoner` answering ``QueryBatch`` es (checked against the contract at every
    #: boundary); "temporal": answers about an object from its time-stamped history
    kind: ClassVar[str] = "static"
    #: the reasoner's card (:mod:`linkkb.reasoners.cards`): a class that names one takes its name,
    #: description, numpy answerer and config dataclass from it, so each is written once
    card: ClassVar[Any] = None
    #: the settings as a dataclass with their defaults (``default_config`` is its ``asdict``; every
    #: config given is checked against it); None: the class's own ``default_config``, unchecked types
    Config: ClassVar[type | None] = None
    #: "package.module:Class" of a class that answers this reasoner's stored models without its heavy
    #: imports (see ``linkkb.reasoners.loading``); "" when the reasoner answers itself
    numpy_answerer: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        card = cls.__dict__.get("card")
        if card is not None:
            cls.name, cls.description, cls.numpy_answerer = card.name, card.description, card.answerer
            if card.config:
                cls.Config = card.config_class()

    def __init__(self, schema: Schema, **config: Any) -> None:
        self.schema = schema
        self.config: dict[str, Any] = self.checked_config(config)
        self.fit_info: dict[str, Any] = {}

    @classmethod
    def checked_config(cls, config: dict[str, Any]) -> dict[str, Any]:
        """``config`` over the defaults, checked: the path every config takes, given by a user or read
        from a stored model's JSON. An unknown key is refused naming the nearest valid one, a value
        of the wrong type (against ``Config``) in one line (``ModelError``)."""
        defaults = cls.default_config()
        unknown = sorted(set(config) - set(defaults))
        if unknown:
            raise ModelError(f"{cls.name}: unknown config key{'s' if len(unknown) > 1 else ''} "
                             f"{', '.join(map(repr, unknown))}{did_you_mean(unknown[0], defaults)} "
                             f"(valid keys: {', '.join(sorted(defaults))})")
        merged = {**defaults, **config}
        if cls.Config is not None:
            check_types(cls.Config, merged, cls.name)
        return merged

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """Hyperparameters and their defaults (JSON-serialisable): ``asdict`` of ``Config``."""
        return dataclasses.asdict(cls.Config()) if cls.Config is not None else {}

    # ---- persistence ------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        """Learned arrays to save (weights, counts). Default: nothing to save."""
        return {}

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        """Restore what ``state`` returned (called on a freshly constructed instance)."""

    def save(self, path: str | Path) -> Path:
        """Write the model folder; returns it."""
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        weights = weights_bytes(self)
        meta = {"reasoner": self.name, "version": self.version, "config": self.config,
                "schema_fingerprint": self.schema.fingerprint, "schema": self.schema.to_dict(),
                "fit_info": _jsonable(self.fit_info)}
        with atomic_write(path / WEIGHTS_FILE, binary=True) as f:     # temp file + rename: never half-written
            f.write(weights)
        write_text(path / CONFIG_FILE, json.dumps(meta, indent=2))
        return path

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, schema={self.schema.name!r})"


class Reasoner(Model):
    """A static reasoner: subclasses set ``name`` and ``description`` and implement ``fit`` and ``predict``."""

    kind: ClassVar[str] = "static"
    #: True when ``p(a | k) * p(b | a, k)`` is the model's own joint (an autoregressive model).
    exact_joint: ClassVar[bool] = False
    #: Names (or fnmatch patterns, ``world-*``) of the datasets the reasoner applies to; None: any data.
    applies_to: ClassVar[tuple[str, ...] | None] = None

    # ---- learning and answering -----------------------------------------------------------------
    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False) -> "Reasoner":
        """Learn from ``train``; use ``valid`` for early stopping or model selection. Deterministic
        given ``seed``. Returns self."""
        raise NotImplementedError

    def predict(self, queries: QueryBatch) -> np.ndarray:
        """(n, n_values) probabilities over each query's target role (see the module docstring)."""
        raise NotImplementedError


def weights_bytes(model: Model) -> bytes:
    """The bytes of ``weights.safetensors`` for a model: what :meth:`Reasoner.save` writes."""
    from safetensors.numpy import save

    return save({k: np.ascontiguousarray(v) for k, v in model.state().items()})


def model_hash(model: Model) -> str:
    """THE model hash of linkkb: sha256 of the saved weights file (``weights.safetensors``), so a
    model in memory, the folder it was saved to, and the same folder loaded again share one hash.
    Provenance (``lk:modelHash``) uses only this definition."""
    import hashlib

    return hashlib.sha256(weights_bytes(model)).hexdigest()


def applies(cls: "type[Reasoner] | Reasoner", data_name: str) -> bool:
    """Whether a reasoner applies to the data set named ``data_name`` (its ``applies_to`` patterns)."""
    from fnmatch import fnmatchcase

    return cls.applies_to is None or any(fnmatchcase(data_name, p) for p in cls.applies_to)


def split_off_valid(train: Dataset, seed: int, fraction: float = 0.15) -> tuple[Dataset, Dataset]:
    """When no valid split is given, hold out ``fraction`` of the training objects for model selection
    (by object, like ``Dataset.split``, so the held-out objects are new to the model)."""
    objects = np.array(sorted(set(train.object_ids.tolist())), dtype=object)
    if len(objects) < 3:
        return train, train
    rng = np.random.default_rng(seed + 7919)
    held = set(objects[rng.permutation(len(objects))[:max(1, int(round(fraction * len(objects))))]].tolist())
    is_held = np.array([o in held for o in train.object_ids])
    return train.subset(np.flatnonzero(~is_held), "train"), train.subset(np.flatnonzero(is_held), "valid")


def normalise_rows(scores: np.ndarray, queries: QueryBatch, schema: Schema) -> np.ndarray:
    """Turn non-negative scores into the ``predict`` contract: zero outside each query's candidates,
    rows summing to one (uniform where every candidate scored zero)."""
    from .metrics import candidate_mask

    mask = candidate_mask(schema, queries)
    out = np.where(mask, np.maximum(scores, 0.0), 0.0)
    total = out.sum(1, keepdims=True)
    uniform = mask / np.maximum(mask.sum(1, keepdims=True), 1)
    return np.where(total > 0, out / np.where(total > 0, total, 1.0), uniform)


def softmax_rows(logits: np.ndarray, queries: QueryBatch, schema: Schema) -> np.ndarray:
    """Softmax of logits over each query's candidates (zero elsewhere)."""
    from .metrics import candidate_mask
    from .numpy_ops import candidate_softmax

    return candidate_softmax(logits, candidate_mask(schema, queries))


def read_model_config(path: str | Path) -> dict:
    """The JSON of a model folder, with clear errors for a missing or corrupt folder."""
    path = Path(path)
    if not path.is_dir():
        raise ModelError(f"model folder {path} does not exist")
    cfg = path / CONFIG_FILE
    if not cfg.exists() or not (path / WEIGHTS_FILE).exists():
        raise ModelError(f"{path} is not a linkkb model folder: it needs {CONFIG_FILE} and {WEIGHTS_FILE}")
    try:
        meta = json.loads(cfg.read_text())
        meta["reasoner"], meta["schema"], meta["schema_fingerprint"]
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise ModelError(f"{cfg} is corrupt: {e}") from None
    return meta


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x
