"""Read data files into observations under a schema choice: ``link`` (default), a schema FILE, or
``infer`` (build the schema from all files given, and say what was inferred).

Formats by suffix: ``.jsonl`` (role-value lines), ``.pkl`` / ``.pickle`` (the raw LINK pickle, loaded
with a safe unpickler), ``.ttl`` / ``.nq`` / ``.nt`` / ``.trig`` / ``.jsonld`` (RDF). No files means
the built-in household world.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Sequence

from linkkb.ontology import Dataset, DataFormatError, Observation, Schema, load_schema, read_jsonl
from linkkb.ontology.canonical import canonicalise, canonicalise_all, schema_for  # noqa: F401  (re-exported)

RDF_SUFFIXES = {".ttl": "turtle", ".nq": "nquads", ".nt": "nt", ".trig": "trig", ".jsonld": "json-ld"}
PICKLE_SUFFIXES = {".pkl", ".pickle"}


def read_file(path: str | Path, schema: Schema | None = None) -> list[Observation]:
    """Observations of one file, in whatever names the file uses (validated later). With a
    ``schema``, a LINK pickle's keys that name its roles (or their aliases) are read as roles too."""
    path = Path(path)
    if not path.exists():
        raise DataFormatError(f"no such data file: {path}")
    suffix = path.suffix.lower()
    if suffix == ".jsonl":
        return read_jsonl(path)
    if suffix in PICKLE_SUFFIXES:
        from linkkb.io.link_pickle import read_link_pickle

        roles = [n for r in schema.roles for n in (r.name, *r.aliases)] if schema is not None else ()
        observations, unknown = read_link_pickle(path, roles)
        if unknown:
            warnings.warn(f"{path}: keys the LINK loader does not know were ignored: {', '.join(sorted(unknown))}",
                          stacklevel=2)
        return observations
    if suffix in RDF_SUFFIXES:
        from linkkb.io.rdf_read import read_rdf_observations

        return read_rdf_observations(path, RDF_SUFFIXES[suffix])
    raise DataFormatError(f"{path}: unknown data format {suffix!r}; use .jsonl, .pkl or one of "
                          f"{', '.join(RDF_SUFFIXES)}")


BUILTIN_SOURCE = "household"


def builtin_observations() -> list[Observation]:
    """The built-in household world (shipped JSONL, regenerable from its seed). Each observation's
    source is ``household``, so a KB holding them knows its data is that world (the ``bayes``
    reasoner applies only to it)."""
    from linkkb.ontology.generators.household import load_observations

    return [o if o.source else Observation(o.pairs, o.object_id, o.instance_id, o.time, BUILTIN_SOURCE, o.iri)
            for o in load_observations()]


def load_observations(paths: Sequence[str | Path] = (), schema: "str | Path | Schema" = "link",
                      report=None) -> tuple[Schema, list[Observation]]:
    """(schema, observations with canonical names) for data files under a schema choice.

    Every pair is checked against the schema before anything is returned, so an unknown role or
    value raises (with the nearest valid names) and nothing is half-read. ``report`` (a callable
    taking a string) is told what ``--schema infer`` inferred.
    """
    observations: list[Observation] = []
    known = None if isinstance(schema, (str, Path)) and str(schema) == "infer" else load_schema(schema)
    for p in paths:
        observations.extend(read_file(p, known))
    if not paths:
        observations = builtin_observations()
    return schema_for(schema, observations, report)


def load_dataset(paths: Sequence[str | Path] = (), schema: "str | Path | Schema" = "link",
                 report=None) -> Dataset:
    """A ``Dataset`` of the files (or of the built-in world when none are given)."""
    sch, observations = load_observations(paths, schema, report)
    name = "household" if not paths else ",".join(Path(p).stem for p in paths)
    return Dataset.from_observations(sch, observations, name=name)
