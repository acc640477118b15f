"""The lexicon of the command parser, built from the ontology (never a hand list of values).

Entries come from the schema (each value's name, skos:prefLabel and skos:altLabel; role names and
aliases) and from the vocabulary (category labels over class values, ``skos:broader``). Phrases are
token tuples, so multiword values (``living room``, ``room temperature``, ``in sink``) match as one.
Plurals are handled when looking a word up (``cups``, ``dishes``, ``brushes``, ``batteries``).
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field

from linkkb.ontology import Schema
from linkkb.ontology.vocabulary import Category, Vocabulary

MAX_PHRASE = 4

#: Words that carry no content of their own; dropped before grounding (never reported).
FILLER = set("""a an the my your our his her their some any this that these those it its one ones thing things
object objects item items something stuff please can could would you u i me us we for to with and or of
is are was were be been being am do does did has have had there here which who whom whose
just also really very kind sort type go look looking help need want let lets let's now quickly
will should shall may might must up down out over by at near next beside around into onto off
which's whats what's where's all every each both leave left put keep kept much many lot lots usually normally probably"""
.split())

#: Prepositions that start a location phrase ("in the sink", "on the counter", "from the kitchen").
PREPOSITIONS = {"in", "inside", "on", "under", "from", "at", "near", "by", "beside", "within", "atop"}

#: Words that ask for room and location (the object-search commands).
SEARCH_VERBS = set("""find where bring get fetch grab collect pick take search locate show give hand carry
retrieve gather fetching finding bringing getting""".split())

#: Question words that open a yes/no question: the value asked about is the last state word after the
#: object ("is the blue bottle full?").
YES_NO = {"is", "are", "was", "were", "does", "do", "did", "has", "have", "isn't", "aren't"}

NEGATIONS = {"not", "no", "non", "never", "n't", "isnt", "isn't", "aren't", "arent", "without"}

#: Question words: a role word that stands alone ("material") asks for that role only when the
#: command has one of these ("what material is the cup").
QUESTION_WORDS = {"what", "which", "how", "what's", "whats"}


@dataclass(frozen=True)
class Entry:
    """One meaning of a phrase: a value of a role, a category of classes, or a role name."""

    kind: str                 # "value" | "category" | "role"
    role: str = ""
    value: str = ""
    category: Category | None = None
    exact: bool = True        # the value's own name (not a synonym)


@dataclass
class Lexicon:
    schema: Schema
    phrases: dict[tuple[str, ...], list[Entry]] = field(default_factory=dict)
    #: place objects after a preposition ("the sink" in "in the sink") -> (preposition, role, value)
    place_objects: dict[tuple[str, ...], list[tuple[str, str, str]]] = field(default_factory=dict)
    #: question phrases -> the role they ask for (the schema's lk:question annotations)
    questions: dict[tuple[str, ...], str] = field(default_factory=dict)
    #: one-word question phrases that are a role's own name: they ask only in a question
    weak: set[tuple[str, ...]] = field(default_factory=set)
    words: set[str] = field(default_factory=set)      # every content word, for suggestions

    @classmethod
    def build(cls, schema: Schema, vocabulary: Vocabulary | None = None) -> "Lexicon":
        lex = cls(schema)
        for role in schema.roles:
            for v in role.values:
                names = [(v, True)] + ([(role.labels[v], True)] if v in role.labels else [])
                names += [(s, False) for s in role.synonyms.get(v, ())]
                for text, exact in names:
                    lex.add(text, Entry("value", role.name, v, exact=exact))
                if schema.domain.is_place(role.name):
                    toks = tokens(role.labels.get(v, v))
                    if len(toks) > 1 and toks[0] in PREPOSITIONS | {"under"}:
                        lex.place_objects.setdefault(tuple(toks[1:]), []).append((toks[0], role.name, v))
            for name in (role.name, *role.aliases):
                lex.add(name, Entry("role", role.name))
        own_names = {tuple(tokens(n)): r.name for r in schema.roles for n in (r.name, *r.aliases)}
        questions = schema.domain.questions or tuple(      # undeclared: "what <role>", "which <role>"
            (f"{w} {n}", r.name) for r in schema.roles for n in (r.name, *r.aliases) for w in ("what", "which"))
        for phrase, role in questions:
            key = tuple(tokens(phrase))
            lex.questions.setdefault(key, role)
            if len(key) == 1 and own_names.get(key) == role:
                lex.weak.add(key)
        for cat in (vocabulary.categories.values() if vocabulary else ()):
            for label in cat.labels:
                lex.add(label, Entry("category", "class", category=cat))
        return lex

    def add(self, text: str, entry: Entry) -> None:
        toks = tuple(tokens(text))
        if not toks or len(toks) > MAX_PHRASE:
            return
        entries = self.phrases.setdefault(toks, [])
        if entry not in entries:
            entries.append(entry)
        self.words.update(toks)

    def lookup(self, toks: tuple[str, ...]) -> list[Entry]:
        """Entries of a phrase, trying singular forms of its last word."""
        for form in forms(toks):
            hit = self.phrases.get(form)
            if hit:
                return hit
        return []


_TOKEN = re.compile(r"[a-z0-9]+(?:'[a-z]+)?")
_ASCII_WORD = re.compile(r"[a-z0-9']+")


def _chunks(text: str) -> list[str]:
    """The text split at white space and punctuation (any script's), apostrophes kept inside words."""
    out, cur = [], []
    for ch in text:
        if ch.isspace() or (ch != "'" and unicodedata.category(ch).startswith("P")):
            if cur:
                out.append("".join(cur))
                cur = []
        else:
            cur.append(ch)
    if cur:
        out.append("".join(cur))
    return out


def tokens(text: str) -> list[str]:
    """Lower-case word tokens; ``_`` and ``-`` split words; "don't" -> "do", "n't"; "child's" stays.

    A word with a character outside the lexicon's alphabet (a Cyrillic ``с`` in ``сup``, an emoji, an
    accent) stays whole, so the parser reports it as not understood instead of reading what is left."""
    text = str(text).lower().replace("_", " ").replace("-", " ").replace("’", "'")
    out = []
    words = []
    for chunk in _chunks(text):
        if _ASCII_WORD.fullmatch(chunk):
            words.extend(_TOKEN.findall(chunk))
        elif chunk.strip("'"):
            words.append(chunk.strip("'"))
    for t in words:
        if t.endswith("n't") and len(t) > 3:
            out.extend([t[:-3] if t != "can't" else "can", "n't"])
        else:
            out.append(t)
    return out


def singulars(word: str) -> list[str]:
    """Candidate singular forms of an English plural (most specific first)."""
    out = []
    if len(word) > 3 and word.endswith("ies"):
        out.append(word[:-3] + "y")
    if len(word) > 4 and word.endswith("ves"):
        out += [word[:-3] + "f", word[:-3] + "fe"]
    if len(word) > 3 and word.endswith("es") and word[-3] in "sxzh":
        out.append(word[:-2])
    if len(word) > 2 and word.endswith("s") and not word.endswith("ss"):
        out.append(word[:-1])
    return out


def forms(toks: tuple[str, ...]) -> list[tuple[str, ...]]:
    return [toks] + [toks[:-1] + (s,) for s in singulars(toks[-1])] if toks else []
