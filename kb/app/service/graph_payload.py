"""The body of a Graph Store write read as RDF: the ``Content-Type`` picks pyoxigraph's parser, a
multipart/form-data body is read part by part (each with its own type), and the triples come back
as N-Triples lines for a SPARQL ``INSERT DATA``."""

from __future__ import annotations

from email.parser import BytesParser
from email.policy import HTTP

from linkkb.app.service.core import ServiceError

MULTIPART = "multipart/form-data"


def triples_text(body: bytes, content_type: str, base: str) -> str:
    """The triples of ``body`` as N-Triples text (relative IRIs resolved against ``base``); 415 for a
    type pyoxigraph does not read, 400 naming the problem for a body that is not that format."""
    media = content_type.split(";")[0].strip().lower()
    if media == MULTIPART:
        return "".join(triples_text(payload, ctype, base) for ctype, payload in parts(body, content_type))
    return _parse(body, media, content_type, base)


def parts(body: bytes, content_type: str) -> list[tuple[str, bytes]]:
    """(Content-Type, bytes) of each part of a multipart/form-data body."""
    message = BytesParser(policy=HTTP).parsebytes(b"Content-Type: " + content_type.encode("latin-1") + b"\r\n\r\n"
                                                  + body)
    if not message.is_multipart():
        raise ServiceError(400, "the multipart/form-data body has no parts (is its boundary right?)", "body")
    out = []
    for part in message.iter_parts():
        payload = part.get_payload(decode=True) or b""
        out.append((part.get("Content-Type", ""), payload))
    return out


def _parse(body: bytes, media: str, content_type: str, base: str) -> str:
    import pyoxigraph as ox

    fmt = ox.RdfFormat.from_media_type(media) if media else None
    if fmt is None:
        readable = ", ".join(f.media_type for f in (ox.RdfFormat.TURTLE, ox.RdfFormat.N_TRIPLES, ox.RdfFormat.RDF_XML,
                                                     ox.RdfFormat.JSON_LD, ox.RdfFormat.N_QUADS, ox.RdfFormat.TRIG))
        raise ServiceError(415, f"unsupported content type {media or '(none)'!r} for a graph: use one of "
                                f"{readable} (or {MULTIPART} of them)", "content-type")
    for param in content_type.split(";")[1:]:
        key, _, value = param.partition("=")
        if key.strip().lower() == "charset" and value.strip().strip('"').lower() not in ("utf-8", "utf8"):
            raise ServiceError(400, f"charset={value.strip()} is not supported: an RDF body must be UTF-8",
                               "content-type")
    try:
        triples = []
        for t in ox.parse(body, format=fmt, base_iri=base):
            if isinstance(t, ox.Quad):
                if not isinstance(t.graph_name, ox.DefaultGraph):
                    raise ServiceError(400, f"the body puts triples in graph {t.graph_name}: a Graph Store "
                                            "request carries one graph (its URL names it)", "body")
                t = t.triple
            triples.append(t)
    except SyntaxError as e:
        raise ServiceError(400, f"the body is not valid {media}: {e}", "body") from None
    return ox.serialize(triples, format=ox.RdfFormat.N_TRIPLES).decode("utf-8")
