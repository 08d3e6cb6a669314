"""Object queries: "apple", "apple in fridge", "fork in the open cabinet", "bread above cabinet".

A query names a target and, optionally, one spatial relation to one reference. The relation set
is Semantic Abstraction's (in, on, on the left of, on the right of, behind, in front of) plus
"above" and "under". A reference may carry a state ("open"/"closed"), which tells the caller
what to do with it before looking, not what to look for.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

# Canonical relations, Semantic Abstraction's first.
RELATIONS: tuple[str, ...] = (
    "in",
    "on",
    "on the left of",
    "on the right of",
    "behind",
    "in front of",
    "above",
    "under",
)
# Other spellings people type, mapped to a canonical relation.
RELATION_ALIASES: dict[str, str] = {
    "inside": "in",
    "inside of": "in",
    "within": "in",
    "on top of": "on",
    "onto": "on",
    "left of": "on the left of",
    "to the left of": "on the left of",
    "right of": "on the right of",
    "to the right of": "on the right of",
    "in back of": "behind",
    "over": "above",
    "below": "under",
    "beneath": "under",
    "underneath": "under",
}
_ARTICLES = {"a", "an", "the", "some", "my"}
# Requests a query may be phrased as ("find the keys", "where are the forks"): dropped before parsing.
_REQUESTS: tuple[tuple[str, ...], ...] = (("where", "is"), ("where", "are"), ("look", "for"), ("search", "for"),
                                          ("find",))
_STATES = {"open": "open", "opened": "open", "closed": "closed", "shut": "closed"}
_WORD = re.compile(r"^[a-z][a-z0-9_\-']*$")


class QueryError(ValueError):
    """The query text could not be read as `target [relation reference]`."""


@dataclass(frozen=True)
class Query:
    """A parsed query. `reference_state` is "open", "closed" or None."""

    text: str
    target: str
    relation: str | None = None
    reference: str | None = None
    reference_state: str | None = None

    @property
    def phrases(self) -> list[str]:
        """Noun phrases a relevancy backend is asked about: the target, then the reference."""
        return [self.target] + ([self.reference] if self.reference else [])

    def __str__(self) -> str:
        if self.relation is None:
            return self.target
        state = f"{self.reference_state} " if self.reference_state else ""
        return f"{self.target} {self.relation} {state}{self.reference}"


def _relation_patterns() -> list[tuple[list[str], str]]:
    """(token sequence, canonical relation), longest first so "on the left of" beats "on"."""
    table = {r: r for r in RELATIONS} | RELATION_ALIASES
    pats = [(k.split(), v) for k, v in table.items()]
    return sorted(pats, key=lambda p: -len(p[0]))


_PATTERNS = _relation_patterns()


def _find_relation(tokens: list[str], start: int = 0) -> tuple[int, int, str] | None:
    """First (position, length, relation) at or after `start`."""
    for i in range(start, len(tokens)):
        for pat, rel in _PATTERNS:
            if tokens[i : i + len(pat)] == pat:
                return i, len(pat), rel
    return None


def _noun_phrase(tokens: list[str], what: str, text: str) -> tuple[str, str | None]:
    """Strip articles and a leading state word; return (phrase, state)."""
    toks = [t for t in tokens if t not in _ARTICLES]
    state = None
    if toks and toks[0] in _STATES:
        state = _STATES[toks[0]]
        toks = [t for t in toks[1:] if t not in _ARTICLES]
    if not toks:
        raise QueryError(f"query {text!r} has no {what}")
    return " ".join(toks), state


def parse_query(text: str) -> Query:
    """Parse `[request] target [relation reference]`; raise QueryError on anything else. A leading
    request ("find", "where is", "look for") is dropped: "find the keys" asks for the keys.

    >>> parse_query("fork in the open cabinet")
    Query(text='fork in the open cabinet', target='fork', relation='in', reference='cabinet', reference_state='open')
    >>> parse_query("find the keys").target
    'keys'
    """
    if not isinstance(text, str):
        raise QueryError(f"query must be a string, got {type(text).__name__}")
    clean = text.strip().lower().rstrip(".?!")
    if not clean:
        raise QueryError("empty query: name an object, e.g. 'apple' or 'apple in fridge'")
    tokens = clean.replace(",", " ").split()
    for request in _REQUESTS:
        if tuple(tokens[:len(request)]) == request and len(tokens) > len(request):
            tokens = tokens[len(request):]
            break
    bad = [t for t in tokens if not _WORD.match(t)]
    if bad:
        raise QueryError(f"query {text!r}: cannot read {bad[0]!r} (use words, e.g. 'apple in fridge')")
    found = _find_relation(tokens)
    if found is None:
        target, state = _noun_phrase(tokens, "target", text)
        if state is not None:
            raise QueryError(f"query {text!r}: 'open'/'closed' describes a reference, not the target")
        return Query(text=text, target=target)
    pos, length, relation = found
    if pos == 0:
        raise QueryError(f"query {text!r} starts with the relation {relation!r}: name the target first")
    rest = tokens[pos + length :]
    if not rest:
        raise QueryError(f"query {text!r}: relation {relation!r} needs a reference after it")
    again = _find_relation(rest)
    if again is not None:
        raise QueryError(
            f"query {text!r} has more than one relation ({relation!r}, {again[2]!r}): use at most one"
        )
    target, tstate = _noun_phrase(tokens[:pos], "target", text)
    if tstate is not None:
        raise QueryError(f"query {text!r}: 'open'/'closed' describes a reference, not the target")
    reference, rstate = _noun_phrase(rest, "reference", text)
    return Query(text=text, target=target, relation=relation, reference=reference, reference_state=rstate)


# Words people use for a receptacle kind -> the receptacle id prefix.
REFERENCE_ALIASES = {
    "refrigerator": "fridge", "fridge": "fridge", "fridge shelf": "fridge_shelf",
    "drawer": "drawer", "cabinet": "cabinet", "cupboard": "cabinet", "countertop": "countertop",
    "counter": "countertop", "shelf": "shelf", "table": "table",
}


def receptacles_for(reference: str | None, receptacle_ids: Sequence[str]) -> list[str]:
    """Receptacle ids a query's reference names: an exact id ("drawer_1"), or a kind ("fridge":
    every fridge shelf); no reference means every receptacle."""
    ids = list(receptacle_ids)
    if reference is None:
        return ids
    key = reference.strip().lower()
    if key.replace(" ", "_") in ids:
        return [key.replace(" ", "_")]
    prefix = REFERENCE_ALIASES.get(key, key.replace(" ", "_"))
    found = [i for i in ids if i.startswith(prefix + "_")]
    if not found:
        raise ValueError(f"the query's reference {reference!r} names no receptacle in this kitchen; "
                         f"have: {', '.join(ids)}")
    return found
