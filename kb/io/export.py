"""Writing a knowledge base to a file or to standard output, and which targets an export refuses.

``path`` ``-`` streams to standard output (no temporary file; the format is ``--format``, else
N-Quads). A regular file, new or existing, is written to a temporary file beside it and renamed over
it (:func:`linkkb.ontology.atomic_write`), so it appears complete or not at all, and a temporary
file that a killed export left is removed by the next export of the same file. Anything else is
refused with one line before any data is read: a symbolic link (a rename would replace the link,
not the file it points to: give the target's path), and a device, FIFO or socket (a rename cannot
replace those, and writing into them is not atomic: export to ``-`` and redirect instead).
"""

from __future__ import annotations

import json
import os
import stat
import sys
from pathlib import Path

from linkkb.ontology import DataFormatError
from linkkb.ontology import namespaces as ns
from linkkb.ontology.jsonl import observation_to_json

from linkkb.arguments import path_arg
from linkkb.facts.core import Facts
from linkkb.facts.rdf import export_format, export_jsonl
from linkkb.facts.reading import observations

STDOUT = "-"
STDOUT_FORMAT = "nq"


def check_target(path: Path) -> None:
    """Refuse (one line, :class:`DataFormatError`) an export target that is not a regular file or a
    new name: a symbolic link, a directory, a device, a FIFO or a socket."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    except OSError as e:
        raise DataFormatError(f"cannot export to {path}: {e.strerror or e}") from None
    if stat.S_ISLNK(st.st_mode):
        raise DataFormatError(f"cannot export to {path}: it is a symbolic link (to {os.readlink(path)}); "
                              f"give the file's own path ({Path(path).resolve()})")
    if stat.S_ISDIR(st.st_mode):
        raise DataFormatError(f"cannot export to {path}: it is a directory; give a file name inside it")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a character device" if stat.S_ISCHR(st.st_mode) else "a block device" if stat.S_ISBLK(st.st_mode)
                else "a FIFO" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                else "not a regular file")
        raise DataFormatError(f"cannot export to {path}: it is {kind}; to write into it, export to "
                              f"standard output and redirect: linkkb export - --format FMT > {path}")


def export(facts: Facts, path: "str | Path", format: str | None = None, predictions: bool = True) -> "Path | str":
    """Write ``kb`` to ``path`` (``"-"``: standard output) as ``nq``, ``trig``, ``ttl``, ``nt`` or
    ``jsonl`` (observations only); the format defaults to the file's suffix. Returns the path."""
    to_stdout = isinstance(path, str) and path == STDOUT
    if to_stdout:
        fmt = export_format("-.nq", format or STDOUT_FORMAT)
    else:
        path = path_arg(path, "the export file")
        fmt = export_format(path, format)
        check_target(path)
    graphs = [ns.OBSERVED_GRAPH] + ([ns.PREDICTED_GRAPH] if predictions else [])
    if not to_stdout:
        if fmt == "jsonl":
            export_jsonl(observations(facts), path)
        else:
            facts.store.dump(path, fmt, graphs)
        return path
    out = sys.stdout.buffer
    sys.stdout.flush()
    if fmt == "jsonl":
        for o in observations(facts):
            out.write((json.dumps(observation_to_json(o)) + "\n").encode())
    else:
        facts.store.dump(out, fmt, graphs)
    out.flush()
    return STDOUT
