"""Commands in English -> KB queries: "find a clean glass cup" -> {class: cup, material: glass,
cleanliness: clean, room x location: ?}.

How a command is read (left to right, longest phrase first):

1. question phrases pick the target roles ("made of" -> material, "what color" -> color); a yes/no
   question ("is the blue bottle full?") asks for the role of its last state word after the object;
   search verbs (find, where, bring, get, collect, ...) and commands without a question ask for the
   schema's search targets (room, location) - minus the roles the command already gives ("from the
   kitchen"); question phrases are the schema's ``lk:question`` annotations;
2. lexicon phrases (ontology labels and synonyms, multiword values, plurals) become known values;
   a word that names values of several roles is read by the next role word ("medium weight") or
   else by the schema's role priority (``lk:rolePriority``), with a note;
3. category words ("dishes", "drinks", "utensils") become virtual evidence that is 1 on the member
   classes and 0 elsewhere (so the answer is P(... | class is one of them)); two values of a
   single-valued role ("a cup or a bowl") likewise;
4. "not" / "n't" + value: virtual evidence 0 on that value, 1 on the others of its role;
5. after a preposition, a place object ("the sink") grounds to the place value with that object
   (values of the schema's place roles whose labels start with a preposition: "in sink");
6. every other word that is not a function word is reported as not understood, with the nearest
   lexicon words as suggestions - never dropped silently. With the optional ``nlp`` extra, an
   out-of-lexicon word may first be grounded by sentence embeddings (``embed.py``).
"""

from __future__ import annotations

import difflib
import unicodedata
from dataclasses import dataclass, field
from typing import Any

from linkkb.ontology import LinkKBError, Query, Schema, load_schema
from linkkb.ontology.evidence import likelihood
from linkkb.ontology.schema import BUILTIN
from linkkb.ontology.vocabulary import Vocabulary, load_vocabulary

from .lexicon import (FILLER, MAX_PHRASE, NEGATIONS, PREPOSITIONS, QUESTION_WORDS,
                      SEARCH_VERBS, YES_NO, Entry, Lexicon, forms, tokens)

NO_SEARCH = "a search command asks for the schema's search targets, and there are none"
MODALS = {"can", "could", "would", "will", "should"}
ARTICLES = {"the", "a", "an", "my", "your", "some", "this", "that", "these", "those", "our", "any"}


def shorten(text: str, limit: int = 40) -> str:
    """``text`` cut to ``limit`` characters for a message, saying how long it was."""
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


class LanguageError(LinkKBError):
    """A command that cannot become a query: empty, or with words that could not be grounded."""


@dataclass(frozen=True)
class Unknown:
    """A word (or phrase) that was not understood, with the nearest lexicon words."""

    word: str
    suggestions: tuple[str, ...] = ()
    reason: str = "not in the lexicon"

    def __str__(self) -> str:
        hint = f" (did you mean {', '.join(repr(s) for s in self.suggestions)}?)" if self.suggestions else ""
        return f"{shorten(self.word)!r}: {self.reason}{hint}"


@dataclass
class Parse:
    """What a command means: known values, soft evidence, targets, and what was not understood.

    ``known``: role -> values (hard). ``any_of``: role -> values the object's value is one of
    (categories, "or"). ``negated``: role -> values it is not. ``asked``: role -> value of a yes/no
    question. ``unknown``: words not understood. ``notes``: readings that a person may want to check.
    """

    text: str
    known: dict[str, list[str]] = field(default_factory=dict)
    any_of: dict[str, list[str]] = field(default_factory=dict)
    negated: dict[str, list[str]] = field(default_factory=dict)
    targets: list[str] = field(default_factory=list)
    asked: dict[str, str] = field(default_factory=dict)
    categories: list[str] = field(default_factory=list)
    unknown: list[Unknown] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def understood(self) -> bool:
        return not self.unknown

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"known": {r: sorted(v) for r, v in self.known.items()}, "targets": list(self.targets)}
        for key in ("any_of", "negated"):
            d = getattr(self, key)
            if d:
                out[key] = {r: sorted(v) for r, v in d.items()}
        if self.asked:
            out["asked"] = dict(self.asked)
        if self.unknown:
            out["unknown"] = [u.word for u in self.unknown]
        return out

    def query(self, schema: Schema, allow_unknown: bool = False) -> Query:
        """The KB query. Raises :class:`LanguageError` when words were not understood (unless
        ``allow_unknown``) or nothing is left to ask."""
        if self.unknown and not allow_unknown:
            raise LanguageError(f"not understood in {shorten(self.text, 200)!r}: "
                                + "; ".join(str(u) for u in self.unknown[:20])
                                + (f"; and {len(self.unknown) - 20} more" if len(self.unknown) > 20 else ""))
        if not self.targets:
            why = next((n for n in self.notes if n.startswith(NO_SEARCH)), "every role it names is given")
            raise LanguageError(f"{self.text!r} asks for nothing the KB can answer ({why})")
        known: dict[str, Any] = {}
        for role, values in self.known.items():
            known[role] = values[0] if len(values) == 1 else list(values)
        for role in set(self.any_of) | set(self.negated):
            allowed = set(self.any_of.get(role, schema.role(role).values)) - set(self.negated.get(role, ()))
            if not allowed:
                raise LanguageError(f"{self.text!r} rules out every {role}")
            known[role] = likelihood({v: 1.0 for v in schema.role(role).values if v in allowed}, role)
        return Query.make(known, self.targets)


class CommandParser:
    """Parses commands against one schema's lexicon (``CommandParser("link")``). ``vocabulary``: the
    schema file whose categories are read (default: the schema's own, for a built-in schema).

    ``embedder``: an optional out-of-lexicon grounder (``linkkb.adapters.language.embed``), tried
    before a word is reported as unknown."""

    def __init__(self, schema: "str | Schema" = "link", vocabulary: str | None = None, embedder=None,
                 nlp: bool = False, threshold: float | None = None) -> None:
        self.schema = load_schema(schema) if not isinstance(schema, Schema) else schema
        if vocabulary is None:          # the categories of the schema's own file, when it is a built-in
            vocabulary = self.schema.name if self.schema.name in BUILTIN else None
        self.vocabulary = load_vocabulary(vocabulary) if vocabulary is not None else Vocabulary()
        self.lexicon = Lexicon.build(self.schema, self.vocabulary)
        if nlp and embedder is None:
            from .embed import DEFAULT_THRESHOLD, EmbeddingGrounder

            embedder = EmbeddingGrounder(self.lexicon, DEFAULT_THRESHOLD if threshold is None else threshold)
        self.embedder = embedder
        self.has_role = set(self.schema.role_names)
        #: what a search command asks for, and which role a word of several roles means (the schema's
        #: lk:searchTargets and lk:rolePriority)
        self.search_targets = tuple(self.schema.domain.search_targets)
        self.priority = {r: i for i, r in enumerate(self.schema.domain.role_priority)}

    # ---- the parse ----------------------------------------------------------------------------------
    def parse(self, text: str) -> Parse:
        if not isinstance(text, str) or not text.strip():
            raise LanguageError("the command is empty: say what to find or ask, e.g. 'find a clean glass cup'")
        raw = tokens(text)
        if not raw:
            raise LanguageError(f"no words in {text!r}")
        p = Parse(text)
        yes_no = raw[0] in YES_NO
        toks = [t for t in raw if t not in ARTICLES]
        items: list[tuple[int, Entry]] = []       # grounded values in order, with their position
        negate_next = False
        search = False
        question = any(t in QUESTION_WORDS for t in toks)
        strong_targets: list[str] = []
        weak_targets: list[str] = []
        after_prep = False
        i = 0
        while i < len(toks):
            t = toks[i]
            if t in MODALS and i + 1 < len(toks) and toks[i + 1] in ("you", "i", "we", "u"):
                i += 1                          # "can you find ...": a modal, not the class can
                continue
            # 1. question phrases
            q = self._question(toks, i)
            if q is not None:
                n, role, weak = q
                (weak_targets if weak else strong_targets).append(role)
                i += n
                after_prep = False
                continue
            # 2. lexicon phrases (longest first)
            n, entries = self._phrase(toks, i)
            if entries:
                entry, n = self._choose(entries, toks, i, n, p)
                if entry.kind == "role":
                    i += n                      # "the color blue": the role word adds nothing
                    continue
                items.append((len(items), entry))
                if negate_next:
                    self._negate(entry, p)
                    negate_next = False
                else:
                    self._add(entry, p)
                i += n
                after_prep = False
                continue
            # 3. a place object after a preposition ("in the sink", "from the fridge")
            if after_prep:
                n, hit = self._place_object(toks, i, toks[i - 1] if i else "")
                if hit:
                    entry = Entry("value", hit[0], hit[1])
                    items.append((len(items), entry))
                    if negate_next:
                        self._negate(entry, p)
                    else:
                        self._add(entry, p)
                    negate_next = False
                    i += n
                    after_prep = False
                    continue
            if t in NEGATIONS:
                negate_next = True
            elif t in SEARCH_VERBS:
                search = True
            elif t in PREPOSITIONS:
                after_prep = True
                i += 1
                continue
            elif t in FILLER or t in QUESTION_WORDS or t in YES_NO or t.isdigit():
                pass
            else:
                self._unknown(t, p)
            after_prep = False
            i += 1
        if negate_next:
            p.notes.append("a negation at the end of the command has no value after it")
        self._targets(p, yes_no, search, question, strong_targets, weak_targets, items)
        return p

    def _question(self, toks: list[str], i: int):
        for n in (3, 2, 1):
            key = tuple(toks[i:i + n])
            role = self.lexicon.questions.get(key) if len(key) == n else None
            if role is not None:
                weak = key in self.lexicon.weak
                if weak and not any(t in QUESTION_WORDS for t in toks):
                    return None
                if n == 1 and weak and self._phrase(toks, i)[0] > 1:
                    return None             # "room temperature" is a value, not "which room"
                return n, role, weak
        return None

    def _phrase(self, toks: list[str], i: int) -> tuple[int, list[Entry]]:
        for n in range(min(MAX_PHRASE, len(toks) - i), 0, -1):
            entries = self.lexicon.lookup(tuple(toks[i:i + n]))
            if entries:
                return n, entries
        return 0, []

    def _choose(self, entries: list[Entry], toks: list[str], i: int, n: int, p: Parse) -> tuple[Entry, int]:
        """One meaning of an ambiguous phrase: a following role word decides, then exact names, then
        the role priority (with a note)."""
        values = [e for e in entries if e.kind != "role"]
        if not values:
            return entries[0], n
        nxt = self.lexicon.lookup(tuple(toks[i + n:i + n + 1])) if i + n < len(toks) else []
        roles_next = {e.role for e in nxt if e.kind == "role"}
        for e in values:
            if e.role in roles_next:
                return e, n + 1
        cats = [e for e in values if e.kind == "category"]
        if cats and len(cats) == len(values):
            return cats[0], n
        exact = [e for e in values if e.exact and e.kind == "value"] or values
        exact.sort(key=lambda e: self.priority.get(e.role, len(self.priority)))
        chosen = exact[0]
        others = sorted({f"{e.role}={e.value}" for e in values if e is not chosen and e.kind == "value"})
        if others:
            p.notes.append(f"{' '.join(toks[i:i + n])!r} read as {chosen.role}={chosen.value} "
                           f"(could also be {', '.join(others)}; say e.g. '{toks[i]} {others[0].split('=')[0]}')")
        return chosen, n

    def _place_object(self, toks: list[str], i: int, prep: str) -> tuple[int, tuple[str, str] | None]:
        """(words used, (place role, value)) of the place object at ``i`` after ``prep``."""
        for n in range(min(MAX_PHRASE, len(toks) - i), 0, -1):
            for form in forms(tuple(toks[i:i + n])):
                hits = self.lexicon.place_objects.get(form)
                if hits:
                    same = [(r, v) for pr, r, v in hits if pr == prep]
                    if len(same) == 1:
                        return n, same[0]
                    if len(hits) == 1:
                        return n, hits[0][1:]
        return 0, None

    def _add(self, entry: Entry, p: Parse) -> None:
        if entry.kind == "category":
            cat = entry.category
            assert cat is not None
            p.categories.append(cat.name)
            members = [m for m in cat.members if m in self.schema.role("class").values]
            if not members:
                p.unknown.append(Unknown(cat.labels[0], (), reason="a category with no class in this schema"))
                return
            prev = p.any_of.get("class")
            p.any_of["class"] = sorted(set(members) & set(prev)) if prev else list(members)
            return
        role = self.schema.role(entry.role)
        have = p.known.setdefault(entry.role, [])
        if entry.value in have:
            return
        if have and not role.multi_valued:
            # "a cup or a bowl": one of them
            p.any_of[entry.role] = sorted(set(p.any_of.get(entry.role, have)) | {entry.value})
            del p.known[entry.role]
            p.notes.append(f"several values of {entry.role} ({', '.join(p.any_of[entry.role])}): read as one of them")
            return
        if entry.role in p.any_of and not role.multi_valued:
            p.any_of[entry.role] = sorted(set(p.any_of[entry.role]) | {entry.value})
            p.known.pop(entry.role, None)
            return
        have.append(entry.value)

    def _negate(self, entry: Entry, p: Parse) -> None:
        if entry.kind == "category":
            cat = entry.category
            assert cat is not None
            p.negated["class"] = sorted(set(p.negated.get("class", [])) | set(cat.members))
            return
        p.negated[entry.role] = sorted(set(p.negated.get(entry.role, [])) | {entry.value})

    def _unknown(self, word: str, p: Parse) -> None:
        if self.embedder is not None:
            hit = self.embedder.ground(word)
            if hit is not None:
                entry, score = hit
                p.notes.append(f"{word!r} grounded by sentence embeddings as {entry.role}="
                               f"{entry.value or entry.category.name} (similarity {score:.2f})")
                self._add(entry, p)
                return
        cands = set(self.lexicon.words) - FILLER
        sugg = difflib.get_close_matches(word, sorted(cands), n=3, cutoff=0.75) if len(word) <= 40 else []
        foreign = list(dict.fromkeys(c for c in word if not c.isascii()))
        if foreign:
            named = ", ".join(f"{c!r} {unicodedata.name(c, f'U+{ord(c):04X}')}" for c in foreign[:3])
            p.unknown.append(Unknown(word, tuple(sugg), reason=f"has characters outside the lexicon's alphabet "
                                                               f"(a-z, 0-9): {named}"))
            return
        p.unknown.append(Unknown(word, tuple(sugg)))

    def _targets(self, p: Parse, yes_no: bool, search: bool, question: bool, strong: list[str],
                 weak: list[str], items: list) -> None:
        if strong or (weak and question):
            targets = list(dict.fromkeys(strong + (weak if question else [])))
        elif question and not yes_no and not search and "class" in self.has_role and not any(
                e.kind == "category" or e.role == "class" for _, e in items):
            targets = ["class"]                 # "what is in the sink": the object itself is asked
        elif yes_no and items:
            # the last state word is the one asked about ("is the blue bottle full?")
            last = None
            for _, e in items:
                if e.kind == "value" and e.role != "class":
                    last = e
            if last is None:
                targets = list(self.search_targets)
            else:
                vals = p.known.get(last.role, [])
                if last.value in vals:
                    vals.remove(last.value)
                    if not vals:
                        del p.known[last.role]
                p.asked[last.role] = last.value
                targets = [last.role]
        else:
            targets = list(self.search_targets)
            if not targets:
                p.notes.append(f"{NO_SEARCH} (schema {self.schema.name!r} declares no lk:searchTargets): "
                               f"ask for a role instead, e.g. 'what {self.schema.role_names[-1]} is ...'")
        given = set(p.known) | set(p.any_of) | set(p.negated)
        out = []
        for t in targets:
            if t in given and not self.schema.role(t).multi_valued:
                if t in self.search_targets and t not in strong:
                    continue                    # "bring me a can from the kitchen": room is given
                dropped = p.known.pop(t, None) or p.any_of.pop(t, None) or p.negated.pop(t, None)
                p.notes.append(f"the command names {t} {dropped} and asks for it: answered without it")
            out.append(t)
        p.targets = out


_DEFAULT: dict[str, CommandParser] = {}


def parse_command(text: str, schema: "str | Schema" = "link") -> Parse:
    """Parse with a cached parser for the schema (``"link"`` by default)."""
    key = schema if isinstance(schema, str) else schema.fingerprint
    if key not in _DEFAULT:
        _DEFAULT[key] = CommandParser(schema)
    return _DEFAULT[key].parse(text)
