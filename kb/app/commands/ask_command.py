"""``linkkb ask "find a clean glass cup"``: a command in English instead of role=value pairs.

The language adapter (``linkkb.adapters.language``) turns the command into a query; object-search
commands (find, where, bring, ...) are answered with ranked places (the schema's search targets) by
``kb.search``, questions ("what is the box made of?") with the distribution over the asked role.
Words that cannot be grounded stop the command with an error naming them (``--partial`` answers
with the rest and prints them as a warning).
"""

from __future__ import annotations

import json


def is_command(text: str) -> bool:
    """A command in words, not ``role=value`` pairs."""
    return bool(text.strip()) and "=" not in text


def check_command(schema, text: str, partial: bool) -> None:
    """Raise (naming the words) when the command cannot become a query."""
    from linkkb.adapters.language import CommandParser

    CommandParser(schema).parse(text).query(schema, allow_unknown=partial)


def answer_command(kb, text: str, reasoner, top: int, as_json: bool, partial: bool, note) -> int:
    from linkkb.adapters.language import CommandParser

    parser = CommandParser(kb.schema)
    parse = parser.parse(text)
    query = parse.query(kb.schema, allow_unknown=partial)
    for u in parse.unknown:
        note(f"warning: not understood: {u}")
    for n in parse.notes:
        note(f"note: {n}")
    shown = {**{r: ",".join(v) for r, v in parse.known.items()},
             **{r: "one of " + ",".join(v) for r, v in parse.any_of.items()},
             **{r: "not " + ",".join(v) for r, v in parse.negated.items()}}
    head = f"{text!r} -> {{{', '.join(f'{r}: {v}' for r, v in shown.items())}}} -> {', '.join(parse.targets)} ?"
    if set(parse.targets) <= set(kb.schema.domain.search_targets):
        result = kb.search(query, reasoner=reasoner, top_k=top)
        if as_json:
            print(json.dumps({"command": text, "parse": parse.as_dict(), "mode": result.mode,
                              "hits": [[*h.values, h.probability] for h in result]}))
            return 0
        print(f"{head} ({result.reasoner}, {result.mode})")
        print(result.table(top))
        return 0
    dist = kb.ask(query, reasoner=reasoner, top_k=None)
    if as_json:
        print(json.dumps({"command": text, "parse": parse.as_dict(), "answer": dist.as_dict()}))
        return 0
    print(f"{head} ({dist.reasoner})")
    for role, value in parse.asked.items():
        print(f"P({role} = {value}) = {dist[value]:.3f}")
    print(dist.table(top))
    return 0
