"""Object detector output (labels and scores) -> class evidence.

The shipped mapping ``data/detector_labels.json`` covers the household labels of COCO and Open
Images: a label maps to a class, to several (role, value) pairs (``wine glass`` -> cup + glass), or to
``null`` (the detector knows it, the ontology has no class for it). Unmapped labels are reported by
name, never guessed. Users extend or override it with their own JSON file of the same shape.

A detection's score vector is a likelihood over classes (virtual evidence):
``L(class) = sum of the scores of the labels that map to it``; a class it can name but did not list
gets ``floor`` (top-k outputs omit small scores). The classes no label of the detector names (a
sponge, for COCO) are handled by one of two documented choices, ``unnamed``:

- ``"other"`` (the default): to the detector they are one class, "something I cannot name", whose
  score is the mass it left over, ``1 - sum(scores)`` (``1 - max(scores)`` for independent scores).
  They share it evenly, so together they weigh as one more label: a confident "cup 0.8" stays a
  confident cup however many classes the detector cannot name;
- ``"renormalise"``: the detector's world is closed: its scores are renormalised over the classes it
  names and the others get ``floor``, as if the object could only be one of them.

Scores must be numbers in [0, 1]; for a softmax head they sum to at most one (``independent=True``
for per-class sigmoid scores, which need not).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

from linkkb.ontology import Schema, UnknownValueError, load_schema
from linkkb.ontology.errors import did_you_mean
from linkkb.ontology.evidence import likelihood

from .evidence import PerceptionError, Reading

LABEL_FILE = Path(__file__).with_name("data") / "detector_labels.json"
SUM_TOLERANCE = 1e-3
#: The choices for the classes a detector cannot name (see the module doc).
UNNAMED = ("other", "renormalise")


@dataclass
class DetectorLabels:
    """Label sets (``coco``, ``open_images``, user sets): label -> pairs, or None for no class."""

    sets: dict[str, dict[str, tuple[tuple[str, str], ...] | None]] = field(default_factory=dict)

    @classmethod
    def load(cls, extra: str | Path | None = None, schema: "str | Schema" = "link") -> "DetectorLabels":
        """The shipped mapping, then ``extra`` (a JSON file of the same shape) on top of it."""
        sch = load_schema(schema)
        out = cls()
        for path in [LABEL_FILE] + ([Path(extra)] if extra is not None else []):
            try:
                data = json.loads(Path(path).read_text())
            except (OSError, json.JSONDecodeError) as e:
                raise PerceptionError(f"cannot read detector label file {path}: {e}") from None
            if not isinstance(data, dict):
                raise PerceptionError(f"{path}: expected an object of label sets")
            for set_name, labels in data.items():
                if set_name.startswith("_"):
                    continue
                if not isinstance(labels, dict):
                    raise PerceptionError(f"{path}: label set {set_name!r} must map labels to classes")
                table = out.sets.setdefault(set_name, {})
                for label, target in labels.items():
                    table[label.lower()] = _pairs(sch, path, label, target)
        return out

    def lookup(self, label_set: str, label: str) -> tuple[tuple[str, str], ...] | None:
        """The pairs of a label; ``None`` for a known label with no class. Raises for an unknown set
        or label (naming the nearest labels)."""
        table = self._table(label_set)
        key = label.lower()
        if key not in table:
            raise PerceptionError(f"label {label!r} is not in label set {label_set!r}{did_you_mean(key, list(table))}")
        return table[key]

    def _table(self, label_set: str) -> dict:
        if label_set not in self.sets:
            raise PerceptionError(f"unknown label set {label_set!r}; known: {', '.join(sorted(self.sets))}")
        return self.sets[label_set]

    def classes(self, label_set: str) -> set[str]:
        """The classes some label of the set names."""
        return {v for pairs in self._table(label_set).values() if pairs for r, v in pairs if r == "class"}


def _pairs(schema: Schema, path, label: str, target) -> tuple[tuple[str, str], ...] | None:
    if target is None:
        return None
    items = {"class": target} if isinstance(target, str) else target
    if not isinstance(items, dict):
        raise PerceptionError(f"{path}: label {label!r} maps to {target!r}; use a class name, a role->value object or null")
    try:
        return tuple(schema.canonical(r, v) for r, v in items.items())
    except UnknownValueError as e:
        raise PerceptionError(f"{path}: label {label!r}: {e}") from None


@dataclass(frozen=True)
class Detection:
    """A detection as evidence: the class reading, other pairs the label implies, unmapped labels."""

    reading: Reading | None
    implied: tuple[Reading, ...]
    unmapped: tuple[str, ...]          # labels with no class, or unknown to the label set
    notes: tuple[str, ...] = ()


def detection(scores: "Mapping[str, float] | Sequence[tuple[str, float]]", label_set: str = "coco",
              sensor: str = "detector", labels: DetectorLabels | None = None, independent: bool = False,
              floor: float = 1e-3, time: str | None = None, unnamed: str = "other",
              schema: "str | Schema" = "link") -> Detection:
    """Turn one detection's label scores into a class likelihood (virtual evidence).

    ``scores``: ``{"cup": 0.7, "wine glass": 0.2}`` or ``[("cup", 0.7), ...]`` (the detector's own
    label names); ``unnamed``: ``"other"`` or ``"renormalise"`` for the classes the detector cannot
    name (the module doc). Raises :class:`PerceptionError` for malformed output (not label/score
    pairs, a score that is not a number in [0, 1], softmax scores summing to more than one) and for
    a bad argument."""
    if unnamed not in UNNAMED:
        raise PerceptionError(f"unnamed={unnamed!r}: use one of {', '.join(UNNAMED)}{did_you_mean(str(unnamed), UNNAMED)}")
    if isinstance(floor, bool) or not isinstance(floor, (int, float)) or not 0.0 <= floor < 1.0:
        raise PerceptionError(f"floor={floor!r}: it must be a number in [0, 1)")
    labels = labels or _default_labels()
    items = _score_items(scores, sensor)
    total = sum(s for _, s in items)
    if not independent and total > 1 + SUM_TOLERANCE:
        raise PerceptionError(f"{sensor}: scores sum to {total:.3f} > 1, so they are not one softmax "
                              "distribution; pass independent=True for per-class (sigmoid) scores")
    lik: dict[str, float] = {}
    implied: dict[tuple[str, str], float] = {}
    unmapped = []
    for label, s in items:
        try:
            pairs = labels.lookup(label_set, label)
        except PerceptionError:
            unmapped.append(label)
            continue
        if pairs is None:
            unmapped.append(label)
            continue
        for r, v in pairs:
            if r == "class":
                lik[v] = lik.get(v, 0.0) + s
            else:
                implied[(r, v)] = implied.get((r, v), 0.0) + s
    notes = []
    if unmapped:
        notes.append(f"labels with no ontology class (not used): {', '.join(unmapped)}")
    named = labels.classes(label_set)
    classes = load_schema(schema).role("class").values
    others = [c for c in classes if c not in named]
    left = max(0.0, 1.0 - (max((s for _, s in items), default=0.0) if independent else total))
    share = left / len(others) if others and unnamed == "other" else floor
    for c in classes:                        # nameable but not in the output (a top-k list): unlikely, not impossible
        lik.setdefault(c, share if c in others else floor)
    if not any(p > 0 for p in lik.values()):
        return Detection(None, (), tuple(unmapped), tuple(notes + ["no score on any ontology class"]))
    mapped_mass = sum(s for label, s in items if label not in unmapped)
    reading = Reading("class", sensor, soft=likelihood(lik, "class"), confidence=min(1.0, mapped_mass),
                      time=time, detail={"scores": dict(items), "label_set": label_set, "unmapped": unmapped})
    extra = tuple(Reading(r, sensor, values=(v,), confidence=min(1.0, s), time=time,
                          detail={"implied_by_label": True}) for (r, v), s in implied.items())
    return Detection(reading, extra, tuple(unmapped), tuple(notes))


def _score_items(scores, sensor: str) -> list[tuple[str, float]]:
    if isinstance(scores, Mapping):
        items = list(scores.items())
    elif isinstance(scores, (list, tuple)):
        items = []
        for x in scores:
            if not (isinstance(x, (list, tuple)) and len(x) == 2 and isinstance(x[0], str)):
                raise PerceptionError(f"{sensor}: malformed detector output {x!r}: expected (label, score) pairs")
            items.append((x[0], x[1]))
    else:
        raise PerceptionError(f"{sensor}: malformed detector output of type {type(scores).__name__}: "
                              "expected {label: score} or [(label, score), ...]")
    if not items:
        raise PerceptionError(f"{sensor}: the detection has no labels")
    out = []
    for label, s in items:
        if not isinstance(label, str) or not label.strip():
            raise PerceptionError(f"{sensor}: a label is {label!r}, not a name")
        if isinstance(s, bool) or not isinstance(s, (int, float)):
            raise PerceptionError(f"{sensor}: the score of {label!r} is {s!r}, not a number")
        if math.isnan(s) or not 0.0 <= s <= 1.0:
            raise PerceptionError(f"{sensor}: the score of {label!r} is {s}; scores must be in [0, 1]")
        out.append((label, float(s)))
    return out


_LABELS: DetectorLabels | None = None


def _default_labels() -> DetectorLabels:
    global _LABELS
    if _LABELS is None:
        _LABELS = DetectorLabels.load()
    return _LABELS
