"""Request bodies a remote store writes: N-Quads streamed in pieces with a spool copy for retries,
and ``INSERT DATA`` updates of N-Triples lines grouped by graph (see :mod:`linkkb.store.remote`)."""

from __future__ import annotations

from typing import Iterator

from linkkb.ontology import DataFormatError


class SpooledBody:
    """The bytes of N-Quads blocks in pieces of about 1 MB, each also written to ``spool``;
    ``check`` runs before each piece, and :meth:`finish` spools what was not sent yet."""

    def __init__(self, blocks: Iterator[str], spool, check=None) -> None:
        self._blocks, self._spool, self._check = blocks, spool, check
        self.count = 0

    def __iter__(self) -> Iterator[bytes]:
        piece: list[str] = []
        size = 0
        for block in self._blocks:
            self.count += 1
            piece.append(block)
            size += len(block)
            if size >= 1 << 20:
                yield self._spooled(piece)
                piece, size = [], 0
        data = self._spooled(piece)
        if data:                        # an empty piece would end a chunked body early
            yield data

    def _spooled(self, piece: list[str]) -> bytes:
        if self._check is not None:
            self._check()
        data = "".join(piece).encode()
        self._spool.write(data)
        return data

    def finish(self) -> None:
        for _ in self:
            pass


def spooled_lines(spool) -> Iterator[str]:
    for line in spool:
        yield line.decode()


def split_graph(line: str) -> tuple[str, str]:
    """(N-Triples body without the final dot, graph IRI) of an N-Quads line written by the KB."""
    body = line.rstrip()
    if not body.endswith(" .") or not body[:-2].endswith(">"):
        raise DataFormatError(f"not an N-Quads line in a named graph: {line!r}")
    body = body[:-2]
    cut = body.rfind(" <")
    if cut < 0:
        raise DataFormatError(f"not an N-Quads line in a named graph: {line!r}")
    return body[:cut], body[cut + 2:-1]


def insert_data(chunk: dict[str, list[str]]) -> str:
    parts = [f"GRAPH <{g}> {{\n" + " .\n".join(body) + " .\n}" for g, body in chunk.items() if body]
    return "INSERT DATA {\n" + "\n".join(parts) + "\n}"
