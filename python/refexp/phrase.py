"""What words say of an object, as the listener understood them: `Phrase`, `Qualifier`, and
`parse` (the engine's grammar; `docs/grammar.md` lists every wording and its rule).

``parse("please hand me the red cup next to the laptop", ["cup", "laptop"])`` reads the
referring phrase inside the utterance: the class ``cup``, one qualifier ``nearest`` to the
phrase ``laptop``, and ``ignored == ("red",)``. Parsing never fails: text is data, and words
the listener cannot use come back as what they are (no object heard, an unknown class, ignored
words), for `refexp.resolve` to answer with a reason.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from . import _refexp
from ._refexp import MAX_UTTERANCE_CHARS

__all__ = ["MAX_UTTERANCE_CHARS", "SIDES", "Parsed", "Phrase", "Qualifier", "parse", "text_of"]

#: The side each (axis, counted from the far end) names: x from the left or the right, y from
#: the top or the bottom, depth from the front or the back, size from the small or the big end.
SIDES = {
    ("x", False): "left",
    ("x", True): "right",
    ("y", False): "top",
    ("y", True): "bottom",
    ("depth", False): "front",
    ("depth", True): "back",
    ("size", False): "small",
    ("size", True): "big",
}
_PEOPLE = {"Speaker": "speaker", "Addressee": "addressee"}


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)([A-Z])", r"_\1", name).lower()


@dataclass(frozen=True)
class Qualifier:
    """One thing words say of the object they mean.

    Attributes:
        kind: ``"position"`` (its place among its class: ``side``, ``rank``), ``"middle"`` (the
            middle one along ``axis``), ``"relations"`` (every relation in ``relations``
            holds to an object of ``references[0]``), ``"nearest"`` / ``"farthest"`` (the one
            of its class nearest to / farthest from ``references[0]``, or from ``person``),
            ``"between"`` (between an object of ``references[0]`` and one of
            ``references[1]``).
        side: for a position: ``"left"``, ``"right"``, ``"top"``, ``"bottom"``, ``"front"``,
            ``"back"``, ``"small"`` or ``"big"``, the end counted from.
        rank: for a position: 0 for the extreme one, 1 for the second from that side, ...
        axis: ``"x"``, ``"y"``, ``"depth"`` or ``"size"`` for a position or the middle.
        person: whose side or distance the words name: ``"speaker"`` ("my left", "nearest
            to me") or ``"addressee"`` ("your left", "nearest to you"); None when nobody's.
        relations: the relation keys said (``"left_of"``, ...), in the frame they were said in.
        references: the phrases of the objects it is measured against.
    """

    kind: str
    side: str | None = None
    rank: int = 0
    axis: str | None = None
    person: str | None = None
    relations: tuple[str, ...] = ()
    references: tuple[Phrase, ...] = ()

    @classmethod
    def _from_json(cls, q: dict[str, Any]) -> Qualifier:
        ((kind, body),) = q.items()
        if kind == "Position":
            pos, who = body
            axis = pos["axis"].lower()
            side = SIDES[(axis, bool(pos["from_end"]))]
            return cls("position", side, int(pos["rank"]), axis, _PEOPLE.get(who))
        if kind == "Middle":
            return cls("middle", axis=str(body).lower())
        if kind == "Relations":
            rels = tuple(_snake(r) for r in body["relations"])
            return cls(
                "relations", relations=rels, references=(Phrase._from_json(body["reference"]),)
            )
        if kind in ("Nearest", "Farthest"):
            ((what, landmark),) = body.items()
            if what == "Person":
                return cls(kind.lower(), person=_PEOPLE[landmark])
            return cls(kind.lower(), references=(Phrase._from_json(landmark),))
        a, b = body
        return cls("between", references=(Phrase._from_json(a), Phrase._from_json(b)))


@dataclass(frozen=True)
class Phrase:
    """What words say of one object: its class and what sets it apart.

    Attributes:
        label: the class key said (`refexp.label_key` of a scene label), the noun heard when
            the scene has no such class, or None for "the one ...".
        plural: a plural was said ("the cups"): several objects are meant.
        qualifiers: what sets it apart, in the order said.
    """

    label: str | None
    plural: bool = False
    qualifiers: tuple[Qualifier, ...] = ()

    @classmethod
    def _from_json(cls, p: dict[str, Any]) -> Phrase:
        quals = tuple(Qualifier._from_json(q) for q in p.get("qualifiers", ()))
        return cls(p.get("class"), bool(p.get("plural")), quals)

    @property
    def form(self) -> str:
        """The shape of the words, as `Expression.form`: ``type`` (the class alone),
        ``position``, ``relation`` / ``relations`` (one or more relations), ``next_to``,
        ``far_from``, ``between``, ``to_you`` (nearest to / farthest from a person), or
        ``combined`` (qualifiers of different kinds)."""
        kinds = set()
        for q in self.qualifiers:
            if q.kind in ("position", "middle"):
                kinds.add("position")
            elif q.kind == "relations":
                kinds.add("relations")
            elif q.person is not None:
                kinds.add("to_you")
            else:
                kinds.add({"nearest": "next_to", "farthest": "far_from"}.get(q.kind, q.kind))
        if not kinds:
            return "type"
        if len(kinds) > 1:
            return "combined"
        (kind,) = kinds
        if kind == "relations" and len(self.relations) == 1:
            return "relation"
        return kind

    @property
    def relations(self) -> tuple[str, ...]:
        """Every relation said, in order."""
        return tuple(r for q in self.qualifiers for r in q.relations)

    @property
    def reference_label(self) -> str | None:
        """The class of the first object it is measured against, if any."""
        refs = [r for q in self.qualifiers for r in q.references]
        return refs[0].label if refs else None

    @property
    def position(self) -> tuple[str, int] | None:
        """The first position said, as ``(side, rank)`` (as `Expression.position`)."""
        for q in self.qualifiers:
            if q.kind == "position" and q.side is not None:
                return (q.side, q.rank)
        return None


@dataclass(frozen=True)
class Parsed:
    """What the listener read in an utterance.

    Attributes:
        phrase: the object meant (`Phrase`).
        known: the object's noun names a class of the scene (or is "one").
        heard_object: any word for an object was heard at all.
        ignored: words it does not know (colours, materials, ...), in order.
        truncated: the utterance was longer than ``MAX_UTTERANCE_CHARS`` and was cut.
    """

    phrase: Phrase
    known: bool = True
    heard_object: bool = True
    ignored: tuple[str, ...] = ()
    truncated: bool = False

    @property
    def target_label(self) -> str:
        """The object's class ("" when none was heard)."""
        return self.phrase.label or ""

    @property
    def form(self) -> str:
        return self.phrase.form

    @property
    def relations(self) -> tuple[str, ...]:
        return self.phrase.relations

    @property
    def reference_label(self) -> str | None:
        return self.phrase.reference_label

    @property
    def position(self) -> tuple[str, int] | None:
        return self.phrase.position


def text_of(words: Any) -> str:
    """The text of an `Expression` or anything with ``text``, of bytes (UTF-8, undecodable
    bytes replaced), or of a string; anything else is read as its ``str()``."""
    if isinstance(words, str):
        return words
    if isinstance(words, (bytes, bytearray)):
        return bytes(words).decode("utf-8", errors="replace")
    text = getattr(words, "text", None)
    return text if isinstance(text, str) else str(words)


def parse(words: Any, labels: Sequence[str] | None = None) -> Parsed:
    """What the listener reads in ``words`` (a string or an `Expression`), for a scene with
    class names ``labels`` (matched by `refexp.label_key`; the longest name wins, so "the
    wine glass" is not read as "the wine"). Without labels, a noun is any word the grammar
    does not know. Never raises for any text."""
    said = text_of(words)
    if labels is not None:
        keys = sorted({_refexp.label_key(str(v)) for v in labels})
        return _parsed(said, keys)
    # No labels: every noun heard is taken as a class, until no new one turns up.
    keys, parsed = [], _parsed(said, [])
    for _ in range(8):
        nouns = sorted(set(keys) | _nouns(parsed.phrase))
        if nouns == keys:
            break
        keys, parsed = nouns, _parsed(said, nouns)
    return parsed


def _parsed(text: str, keys: list[str]) -> Parsed:
    body, known, heard, ignored, truncated = _refexp.parse_words(text, keys)
    return Parsed(Phrase._from_json(json.loads(body)), known, heard, tuple(ignored), truncated)


def _nouns(p: Phrase) -> set[str]:
    """Every class a phrase names, its references' included."""
    out = {p.label} if p.label else set()
    for q in p.qualifiers:
        for r in q.references:
            out |= _nouns(r)
    return out
