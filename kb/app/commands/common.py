"""Arguments and helpers shared by subcommands."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from linkkb.ontology.text import table  # noqa: F401  (re-exported for the commands)

if TYPE_CHECKING:
    from linkkb.ontology import Dataset
    from linkkb.knowledge_base import KnowledgeBase


def add_data_arguments(p: argparse.ArgumentParser, required: bool = False) -> None:
    """``--data FILE ...`` (JSONL, LINK pickle or RDF; default: the built-in world) and ``--schema``."""
    p.add_argument("--data", nargs="+", default=[], required=required, metavar="FILE",
                   help="data files: .jsonl, LINK .pkl, .ttl/.nq (default: the built-in household world)")
    p.add_argument("--schema", default="link", metavar="link|FILE|infer",
                   help="schema: 'link' (default), a Turtle/JSON schema file, or 'infer' from the data")


def add_store_arguments(p: argparse.ArgumentParser) -> None:
    """The options every command that reads or writes a KB takes: ``--kb DIR``, ``--store KIND``,
    ``--lock-timeout``, and the remote store's ``--endpoint``, ``--update-endpoint``, ``--gsp-endpoint``
    (credentials from the environment, the same for every command)."""
    p.add_argument("--store", default=None, metavar="KIND",
                   help="store kind: 'oxigraph' (default), 'memory' (rdflib), 'sparql' (remote, with --endpoint)")
    add_kb_argument(p)
    g = p.add_argument_group("remote SPARQL store (--store sparql; credentials from LINKKB_SPARQL_USER/"
                             "PASSWORD or LINKKB_SPARQL_TOKEN; without --kb, kb.json and the models live in "
                             "$XDG_DATA_HOME/linkkb/remote/, see docs/stores.md)")
    g.add_argument("--endpoint", default=None, metavar="URL", help="SPARQL 1.1 query URL")
    g.add_argument("--update-endpoint", default=None, metavar="URL",
                   help="SPARQL 1.1 update URL (default: .../query -> .../update, else the query URL)")
    g.add_argument("--gsp-endpoint", default=None, metavar="URL",
                   help="Graph Store Protocol URL for bulk writes and reads (optional)")
    g.add_argument("--endpoint-timeout", type=seconds, default=None, metavar="SECONDS",
                   help="how long one answer of the store may take, read whole (default 30; "
                        "LINKKB_SPARQL_TIMEOUT)")


def store_from_args(args: argparse.Namespace):
    """``--store`` as given, or the remote store when ``--store sparql`` / ``--endpoint`` is used."""
    kind = getattr(args, "store", None)
    endpoint = getattr(args, "endpoint", None)
    if endpoint is None and kind != "sparql":
        return kind
    from linkkb.store.factory import open_store

    if kind not in (None, "sparql"):
        from linkkb.ontology import LinkKBError

        raise LinkKBError(f"--endpoint is for --store sparql, not --store {kind}")
    if getattr(args, "endpoint_timeout", None):     # also for a store that kb.json names
        os.environ["LINKKB_SPARQL_TIMEOUT"] = str(args.endpoint_timeout)
    if endpoint is None and getattr(args, "kb", None):
        return "sparql"                     # the KB folder's kb.json names the endpoint
    return open_store("sparql", endpoint=endpoint, update=args.update_endpoint, gsp=args.gsp_endpoint)


def uses_kb(args: argparse.Namespace) -> bool:
    """Whether the command works on a stored KB (``--kb DIR`` or a remote store), not on data files."""
    return bool(getattr(args, "kb", None) or getattr(args, "store", None) == "sparql"
                or getattr(args, "endpoint", None))


def kb_folder(args: argparse.Namespace, store: object = None) -> "Path | None":
    """The KB folder of a command: ``--kb DIR``, else for a remote store (``--store sparql``) its
    own folder under the data home (:func:`linkkb.store.folder.remote_folder`), else None (in memory)."""
    if getattr(args, "kb", None):
        return Path(args.kb)
    if getattr(store, "kind", None) == "sparql" and hasattr(store, "query_url"):
        from linkkb.store.folder import remote_folder

        return remote_folder(store.query_url)
    return None


def open_kb(args: argparse.Namespace, read_only: bool = True, keep_models: bool = False) -> "KnowledgeBase":
    """The KB a command works on, opened once: ``--kb DIR``; a remote store (``--store sparql
    --endpoint URL``) with its folder from :func:`kb_folder` (made when ``keep_models`` or a writer
    needs it, else the store alone); or an in-memory KB of ``--data`` files / the built-in world."""
    from linkkb.knowledge_base import META_FILE, KnowledgeBase
    from linkkb.ontology import DataFormatError

    store = store_from_args(args)
    folder = kb_folder(args, store)
    data, schema = getattr(args, "data", None) or [], getattr(args, "schema", None) or "link"
    timeout = getattr(args, "lock_timeout", 30.0)
    if folder is not None and not getattr(args, "kb", None) and not (folder / META_FILE).exists():
        if read_only and not keep_models:
            return KnowledgeBase.open(None, store, (), schema, report=note)     # the remote store alone
        KnowledgeBase(None if schema == "infer" else schema, store=store, path=folder, lock_timeout=timeout,
                      report=note).close()
        store = store_from_args(args)       # closing the KB closed that store object
    if folder is not None and data:
        raise DataFormatError("give either a KB (--kb DIR or --store sparql --endpoint URL) or data files "
                              "(--data), not both; add files to a KB with 'linkkb import FILE --kb DIR'")
    return KnowledgeBase.open(folder, store, data, schema, report=note, read_only=read_only, lock_timeout=timeout)


def refuse_data_beside_kb(args: argparse.Namespace) -> None:
    """One error for a command given both a stored KB and ``--data`` files."""
    from linkkb.ontology import DataFormatError

    if args.data:
        raise DataFormatError("give either a KB (--kb DIR or --store sparql --endpoint URL) or data files "
                              "(--data), not both")


def answering_kb(args: argparse.Namespace) -> "KnowledgeBase":
    """The KB a read-only command answers from: the stored KB (``--kb DIR`` or a remote store) opened
    read-only, else an in-memory KB of the ``--data`` files (the built-in world without any)."""
    from linkkb.knowledge_base import KnowledgeBase

    if uses_kb(args):
        refuse_data_beside_kb(args)
        return open_kb(args, read_only=True)
    return KnowledgeBase.from_sources(args.data, args.schema, report=note)


def add_kb_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--kb", default=None, metavar="DIR", help="on-disk KB folder (Oxigraph); default: in memory")
    p.add_argument("--lock-timeout", type=seconds, default=30.0, metavar="SECONDS",
                   help="how long to wait while another process writes the KB folder (default 30)")


def _checked(text: str, convert, what: str, ok, must: str):
    """``convert(text)`` for argparse, or one clear error: not ``what`` at all, or not ``ok`` (``must``)."""
    try:
        x = convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
    if not ok(x):
        raise argparse.ArgumentTypeError(f"{must}, not {text.strip()}")
    return x


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _checked(text, int, "a whole number", lambda n: n >= 1, "must be at least 1")


def seed(text: str) -> int:
    """argparse type: a random seed, a whole number in [0, 2**32)."""
    from linkkb.ontology.numbers import MAX_SEED

    return _checked(text, int, "a whole number", lambda n: 0 <= n <= MAX_SEED,
                    f"a seed must be a whole number from 0 to {MAX_SEED}")


def port(text: str) -> int:
    """argparse type: a TCP port, 0 to 65535 (0: any free port)."""
    return _checked(text, int, "a whole number", lambda n: 0 <= n <= 65535, "a port must be from 0 to 65535")


def known_reasoner(name: str) -> None:
    """Refuse an unknown reasoner, or one whose plugin failed to import, before any work is done
    or announced (``ReasonerError`` naming the plugin and its import error)."""
    from linkkb.reasoners.registry import get_reasoner

    get_reasoner(name, kind="static")


def seconds(text: str) -> float:
    """argparse type: a number of seconds >= 0."""
    return _checked(text, float, "a number of seconds", lambda x: 0 <= x < float("inf"),
                    "must be a number of seconds >= 0")


def fraction(text: str) -> float:
    """argparse type: a fraction in (0, 1)."""
    return _checked(text, float, "a number", lambda x: 0 < x < 1, "must be a fraction between 0 and 1")


#: How much the command says on stderr: 0 with ``--quiet`` (errors only), 1 by default (notes and,
#: on a terminal, progress bars), 2 with ``-v`` (also each HTTP request and linkkb's log at INFO),
#: 3 with ``-vv`` (DEBUG). Set once by :func:`set_verbosity` from the command line.
VERBOSITY = [1]


def set_verbosity(level: int) -> None:
    """Apply ``--quiet`` / ``-v``: notes and progress bars off at 0; Python logging of linkkb and
    its HTTP client to stderr at 2 (INFO) and 3 (DEBUG); warnings off at 0."""
    import logging
    import warnings

    VERBOSITY[0] = level
    if level <= 0:
        warnings.simplefilter("ignore")
    if level >= 2:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        for name in ("linkkb", "httpx", "uvicorn"):
            logger = logging.getLogger(name)
            logger.setLevel(logging.DEBUG if level >= 3 else logging.INFO)
            logger.addHandler(handler)


def note(msg: str) -> None:
    """A message to the user on stderr (not with ``--quiet``)."""
    if VERBOSITY[0] > 0:
        print(msg, file=sys.stderr)


def show_progress(args: "argparse.Namespace | None" = None) -> bool:
    """Whether to draw progress bars: only on a terminal (a log file gets no ``\\r`` updates), not
    with ``--quiet`` nor the command's own ``--no-progress``."""
    if VERBOSITY[0] <= 0 or getattr(args, "no_progress", False):
        return False
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def dataset_from_args(args: argparse.Namespace) -> "Dataset":
    from linkkb.io.sources import load_dataset

    return load_dataset(args.data, args.schema, report=note)
