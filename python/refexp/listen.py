"""The listener's side: which object does "the A REL the B" mean?

A robot needs both directions. It describes its own choice with `describe`. When a person says
"the cup behind the book", it needs to know which cup. `resolve` answers that, in the manner of
a person reading the scene (the soft listener):

* every object o of class A is scored by the best reference v of class B:
  `max_v prod_REL P(REL | o, v) * exp(-d(o, v) / sigma)`, where P is the RPN presence of a
  model and d is the distance between the normalised box centres;
* the best-scoring object is the referent;
* the expression is unclear when the runner-up scores within a relative `margin` of the best,
  or when nothing scores at all.

`resolve_strict` is the paper's geometric rules instead. An object fits when every relation
said holds to some object of class B, and the expression is clear only when exactly one
object of class A fits.

Both accept an `Expression` or a string ("the cup to the left of the book"; KRREG's "behind and
to the left of" too). Labels match their display form: case and underscores do not matter.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._convert import as_array, to_xyxy
from ._refexp import PHRASES, RELATIONS, rule_relations
from .errors import InputError
from .model import Model

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_SIGMA",
    "Parsed",
    "Resolution",
    "parse",
    "resolve",
    "resolve_strict",
]

#: Distance scale of the soft listener, in normalised image units.
DEFAULT_SIGMA = 0.3
#: The soft listener is unsure when the runner-up scores at least (1 - margin) x the best.
DEFAULT_MARGIN = 0.1


@dataclass(frozen=True)
class Parsed:
    """An expression's parts: the target class, the relation keys said and the reference class
    (empty and None for a bare "the cup")."""

    target_label: str
    relations: tuple[str, ...]
    reference_label: str | None


@dataclass(frozen=True)
class Resolution:
    """What a listener understood.

    Attributes:
        referent: index of the object meant, or None when unclear.
        score: the referent's score (the best score when unclear).
        unclear: True when the listener cannot tell.
        scores: the score of every object of the target's class, by index.
    """

    referent: int | None
    score: float
    unclear: bool
    scores: dict[int, float] = field(default_factory=dict)


def _norm(label: str) -> str:
    return " ".join(str(label).replace("_", " ").lower().split())


def parse(expression: Any, labels: Sequence[str] | None = None) -> Parsed:
    """The parts of an `Expression` (or anything with `target_label`, `relations` and
    `reference_label`) or of a string "the A REL [and REL] the B".

    With `labels`, class names are matched against them; the longest match wins, so
    "the wine glass" is not read as "the wine".

    Raises:
        InputError: the string does not have that form.
    """
    if not isinstance(expression, str):
        try:
            return Parsed(
                _norm(expression.target_label),
                tuple(expression.relations),
                None if expression.reference_label is None else _norm(expression.reference_label),
            )
        except AttributeError as e:
            raise InputError("expression must be a refexp.Expression or a string") from e
    text = _norm(expression).rstrip(".!?")
    if not text.startswith("the "):
        raise InputError(f"expected 'the <object> <relation> the <object>', got {expression!r}")
    rest = text[4:]
    phrases = sorted(zip(PHRASES, RELATIONS), key=lambda p: -len(p[0]))
    names = sorted({_norm(v) for v in labels}, key=len, reverse=True) if labels else []
    target = next((n for n in names if rest == n or rest.startswith(n + " ")), None)
    if target is None:
        # Without a known label: the target is everything before the first relation phrase.
        cut = min((i for i in (rest.find(" " + p + " ") for p, _ in phrases) if i >= 0), default=-1)
        target = rest if cut < 0 else rest[:cut]
    rest = rest[len(target) :].strip()
    rels: list[str] = []
    while rest and not rest.startswith("the "):
        for phrase, key in phrases:
            if rest.startswith(phrase):
                rels.append(key)
                rest = rest[len(phrase) :].strip()
                if rest.startswith("and "):
                    rest = rest[4:]
                break
        else:
            raise InputError(f"no relation phrase in {expression!r} (known: {', '.join(PHRASES)})")
    if rels and not rest.startswith("the "):
        raise InputError(f"expected 'the <object>' after the relation in {expression!r}")
    reference = rest[4:].strip() if rels else None
    if not target or (rels and not reference):
        raise InputError(f"expected 'the <object> <relation> the <object>', got {expression!r}")
    return Parsed(target, tuple(rels), reference)


def _scene(
    boxes: Any, labels: Any, image_size: Any, box_format: str
) -> tuple[np.ndarray, list[str]]:
    """Normalised xyxy boxes and display labels, validated as `describe` validates them."""
    raw = as_array(boxes)
    rule_relations(raw, raw, image_size, box_format)  # raises InputError naming a bad box
    b = to_xyxy(raw, box_format)
    if len(b) == 0:
        raise InputError("the scene has no objects")
    labels = as_array(labels)
    if isinstance(labels, np.ndarray):
        labels = labels.tolist()
    if isinstance(labels, (str, bytes)) or not isinstance(labels, (list, tuple)):
        raise InputError("labels must be a sequence of N strings")
    if not all(isinstance(v, str) and v.strip() for v in labels):
        raise InputError("labels must be non-empty strings")
    labs = list(labels)
    if len(labs) != len(b):
        raise InputError(f"got {len(b)} boxes but {len(labs)} labels")
    if image_size is not None:
        w, h = image_size
        b /= np.array([w, h, w, h], dtype=np.float64)
    return b, [_norm(v) for v in labs]


def _members(labels: list[str], name: str | None) -> list[int]:
    return [i for i, v in enumerate(labels) if v == name]


def resolve(
    expression: Any,
    boxes: Any,
    labels: Any,
    *,
    image_size: tuple[float, float] | None = None,
    box_format: str = "xyxy",
    model: Model | None = None,
    sigma: float = DEFAULT_SIGMA,
    margin: float = DEFAULT_MARGIN,
) -> Resolution:
    """Which object `expression` means (the soft listener; see the module docs).

    Args:
        expression: a `refexp.Expression` or a string such as "the cup behind the book".
        boxes, labels, image_size, box_format: the scene, as for `refexp.describe`.
        model: whose RPN judges P(REL | o, v). The default is the bundled model,
            ``Model.default()``, which is also ``describe``'s default speaker: to judge a
            model's own words fairly, pass a model with other weights (``refexp eval``
            refuses a judge with the speaker's ``content_hash``).
        sigma: distance scale (normalised image units); larger trusts far references more.
        margin: relative margin below which the best two are a tie (unclear).
    """
    if not (sigma > 0 and math.isfinite(sigma)) or not (0 <= margin < 1):  # NaN fails too
        raise InputError(f"sigma must be > 0 and margin in [0, 1), got {sigma}, {margin}")
    b, labs = _scene(boxes, labels, image_size, box_format)
    said = parse(expression, labs)
    targets = _members(labs, said.target_label)
    if not said.relations:
        return _decide({i: 1.0 for i in targets}, margin)
    refs = _members(labs, said.reference_label)
    pairs = [(o, v) for o in targets for v in refs if v != o]
    if not pairs:
        return _decide({i: 0.0 for i in targets}, margin)
    o_idx, v_idx = (np.array(x) for x in zip(*pairs))
    p = (model or Model.default()).presence(b[o_idx], b[v_idx])
    cols = [RELATIONS.index(r) for r in said.relations]
    centre = (b[:, :2] + b[:, 2:]) / 2
    dist = np.linalg.norm(centre[o_idx] - centre[v_idx], axis=1)
    fit = np.prod(p[:, cols], axis=1) * np.exp(-dist / sigma)
    scores = {i: 0.0 for i in targets}
    for o, s in zip(o_idx.tolist(), fit.tolist()):
        scores[o] = max(scores[o], s)
    return _decide(scores, margin)


def resolve_strict(
    expression: Any,
    boxes: Any,
    labels: Any,
    *,
    image_size: tuple[float, float] | None = None,
    box_format: str = "xyxy",
) -> Resolution:
    """Which object `expression` means by the paper's geometric rules: clear only when exactly
    one object of the target's class has every relation said to some object of the reference's
    class."""
    b, labs = _scene(boxes, labels, image_size, box_format)
    said = parse(expression, labs)
    targets = _members(labs, said.target_label)
    if not said.relations:
        fits = {i: 1.0 for i in targets}
    else:
        refs = _members(labs, said.reference_label)
        cols = [RELATIONS.index(r) for r in said.relations]
        fits = {}
        for o in targets:
            others = [v for v in refs if v != o]
            if not others:
                fits[o] = 0.0
                continue
            held = rule_relations(b[[o] * len(others)], b[others], box_format="xyxy")
            fits[o] = 1.0 if bool(np.any(np.all(held[:, cols], axis=1))) else 0.0
    winners = [i for i, s in fits.items() if s > 0]
    if len(winners) == 1:
        return Resolution(winners[0], 1.0, False, fits)
    return Resolution(None, 1.0 if winners else 0.0, True, fits)


def _decide(scores: dict[int, float], margin: float) -> Resolution:
    ranked = sorted(scores.items(), key=lambda kv: (-kv[1], kv[0]))
    if not ranked or ranked[0][1] <= 0:
        return Resolution(None, 0.0, True, scores)
    best, s1 = ranked[0]
    if len(ranked) > 1 and ranked[1][1] >= (1 - margin) * s1:
        return Resolution(None, s1, True, scores)
    return Resolution(best, s1, False, scores)
