"""The listener's side: which object does "the cup to the left of the book" mean?

A robot needs both directions. It describes its own choice with `describe`. When a person says
"the cup behind the book", it needs to know which cup. `resolve` answers that, in the manner of
a person reading the scene (the soft listener), and `resolve_strict` by the paper's rules.
Both understand every form the speaker says:

* ``the cup`` (the class alone);
* ``the cup to the left of the book`` and KRREG's ``the cup behind and to the left of the book``;
* ``the cup to the left of the book and behind the plate`` (two relations);
* ``the cup on the left`` / ``on the right`` / ``at the top`` / ``at the bottom``, and
  ``the second cup from the left`` (``third``, ... ; ``from the right``, ``from the top``,
  ``from the bottom``); ``on your left`` and ``from your right`` mean the same sides.

``frame="facing"`` hears the words of a person facing the camera: their left is the image's
right, and their "in front of" is nearer to them, so farther from the camera. With ``depth``
(metres per object) "in front of" and "behind" are judged by depth, as `refexp.describe`
says them. When words are unclear, `clarify` asks back with a question that names the
candidates.

How they score every object o of the class said (the engine's ``listen`` module, shared with
the checked speaker, so that what the speaker checks is what the listener does):

* soft: a relation clause scores ``max_v prod_REL P(REL | o, v) * exp(-d(o, v) / sigma)`` over
  the objects v of the reference's class, P from a model's RPN and d between normalised box
  centres; clauses multiply. A position scores 1 for the object at that rank and
  ``exp(-gap / extent)`` for the others (the distance to it along the axis, in mean box sizes);
* strict: 1 when every clause has a reference for which the paper's rule of every relation
  holds; a position only when the ranked object's neighbours are at least
  ``refexp.listen.POSITION_GAP`` box sizes away;
* the best object is the referent, unless the runner-up scores at least ``(1 - margin)`` of it
  (then the words are unclear). ``lead`` is ``(best - second) / best``.

Labels match their display form: case and underscores do not matter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from . import _refexp
from ._convert import as_array
from ._refexp import PHRASES, RELATIONS
from .api import describe_all
from .errors import InputError
from .model import Model

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_SIGMA",
    "POSITION_GAP",
    "SIDES",
    "Clarification",
    "Parsed",
    "Resolution",
    "clarify",
    "decide",
    "hear_prepared",
    "parse",
    "resolve",
    "resolve_strict",
]

#: Distance scale of the soft listener, in normalised image units.
DEFAULT_SIGMA: float = _refexp.DEFAULT_SIGMA
#: The soft listener is unsure when the runner-up scores at least (1 - margin) x the best.
DEFAULT_MARGIN = 0.1
#: Smallest gap (in mean box sizes) the strict listener takes as a clear ordering.
POSITION_GAP: float = _refexp.POSITION_GAP
#: The sides a position is counted from, and their words.
SIDES = {
    "left": "on the left",
    "right": "on the right",
    "top": "at the top",
    "bottom": "at the bottom",
}
ORDINALS = ("second", "third", "fourth", "fifth")


@dataclass(frozen=True)
class Parsed:
    """An expression's parts: the target class, then either clauses (each: the relation keys
    said and the reference class), a position (side, rank), or neither ("the cup")."""

    target_label: str
    clauses: tuple[tuple[tuple[str, ...], str], ...] = ()
    position: tuple[str, int] | None = None

    @property
    def form(self) -> str:
        """``type``, ``relation``, ``relations`` or ``position``, as `Expression.form`."""
        if self.position is not None:
            return "position"
        if not self.clauses:
            return "type"
        return "relation" if len(self.relations) == 1 else "relations"

    @property
    def relations(self) -> tuple[str, ...]:
        """Every relation said, in order."""
        return tuple(r for rels, _ in self.clauses for r in rels)

    @property
    def reference_label(self) -> str | None:
        """The first clause's reference class."""
        return self.clauses[0][1] if self.clauses else None


@dataclass(frozen=True)
class Resolution:
    """What a listener understood.

    Attributes:
        referent: index of the object meant, or None when unclear.
        score: the best score.
        unclear: True when the listener cannot tell.
        scores: the score of every object of the target's class, by index.
        lead: ``(best - second) / best``: how clearly the best one wins (0 when nothing
            scores).
    """

    referent: int | None
    score: float
    unclear: bool
    scores: dict[int, float] = field(default_factory=dict)
    lead: float = 0.0


def _norm(label: str) -> str:
    return " ".join(str(label).replace("_", " ").lower().split())


def _label_at(rest: str, names: list[str], follow: str, stops: Sequence[str]) -> str:
    """The class name that ``rest`` starts with: the longest known name followed by the end or
    ``follow``; else everything up to the first of ``stops`` (or the end)."""
    for n in names:
        if rest == n or rest.startswith(n + follow):
            return n
    cut = min((i for i in (rest.find(s) for s in stops) if i >= 0), default=-1)
    return rest if cut < 0 else rest[:cut]


def parse(expression: Any, labels: Sequence[str] | None = None) -> Parsed:
    """The parts of an expression: an `Expression` (or anything with ``text``) or a string.

    With ``labels``, class names are matched against them; the longest match wins, so
    "the wine glass" is not read as "the wine".

    Raises:
        InputError: the words have none of the forms the listeners understand.
    """
    if not isinstance(expression, str):
        text = getattr(expression, "text", None)
        if not isinstance(text, str):
            raise InputError("expression must be a refexp.Expression or a string")
        if not text:
            raise InputError("the expression is empty (the method said nothing)")
        expression = text
    text = _norm(expression).rstrip(".!?").strip()
    # "on your left" names the same side as "on the left" (in the listener's frame).
    text = text.replace(" your left", " the left").replace(" your right", " the right")
    if not text.startswith("the ") or text.endswith(" and"):
        raise InputError(f"expected 'the <object> ...', got {expression!r}")
    rest = text[4:]
    names = sorted({_norm(v) for v in labels}, key=len, reverse=True) if labels else []
    phrases = sorted(zip(PHRASES, RELATIONS), key=lambda p: -len(p[0]))
    # "the second cup from the left"
    first = rest.split(" ", 1)
    if first[0] in ORDINALS and len(first) == 2:
        body = first[1]
        for side in SIDES:
            tail = f" from the {side}"
            if body.endswith(tail) and body[: -len(tail)]:
                return Parsed(body[: -len(tail)], (), (side, ORDINALS.index(first[0]) + 1))
    # "the cup on the left"
    for side, words in SIDES.items():
        if rest.endswith(" " + words):
            label = rest[: -len(words) - 1]
            if label and (not names or label in names):
                return Parsed(label, (), (side, 0))
    target = _label_at(rest, names, " ", [" " + p + " " for p, _ in phrases])
    rest = rest[len(target) :].strip()
    if not target:
        raise InputError(f"expected 'the <object> ...', got {expression!r}")
    clauses: list[tuple[tuple[str, ...], str]] = []
    while rest:
        rels: list[str] = []
        while not rest.startswith("the "):
            phrase = next(((p, k) for p, k in phrases if rest.startswith(p + " ")), None)
            if phrase is None:
                raise InputError(
                    f"no relation phrase in {expression!r} (known: {', '.join(PHRASES)})"
                )
            rels.append(phrase[1])
            rest = rest[len(phrase[0]) :].strip()
            if rest.startswith("and "):
                rest = rest[4:]
        if not rels:
            raise InputError(f"expected a relation before 'the' in {expression!r}")
        rest = rest[4:]
        ref = _label_at(rest, names, " and ", [" and " + p + " " for p, _ in phrases])
        if not ref:
            raise InputError(f"expected 'the <object>' after the relation in {expression!r}")
        clauses.append((tuple(rels), ref))
        rest = rest[len(ref) :].strip()
        if rest:
            if not rest.startswith("and "):
                raise InputError(f"unexpected words {rest!r} in {expression!r}")
            rest = rest[4:]
            if not rest:
                raise InputError(f"expected a relation after 'and' in {expression!r}")
    return Parsed(target, tuple(clauses), None)


def _labels(labels: Any) -> list[str]:
    """The labels as given, checked to be non-empty strings (the listener matches words
    against class names, so integer ids are not accepted here)."""
    labels = as_array(labels)
    if hasattr(labels, "tolist"):
        labels = labels.tolist()
    if isinstance(labels, (str, bytes)) or not isinstance(labels, (list, tuple)):
        raise InputError("labels must be a sequence of N strings")
    if not all(isinstance(v, str) and v.strip() for v in labels):
        raise InputError("labels must be non-empty strings")
    return list(labels)


def _hear(
    expression: Any,
    boxes: Any,
    labels: Any,
    model: Model | None,
    sigma: float,
    margin: float,
    image_size: Any,
    box_format: str,
    frame: str,
    depth: Any,
) -> tuple[Parsed, Resolution]:
    raw = _labels(labels)
    scene = _refexp.Scene(
        as_array(boxes),
        raw,
        image_size,
        box_format,
        None,
        None if depth is None else as_array(depth),
    )
    return hear_prepared(expression, scene, model, sigma, margin, frame)


def hear_prepared(
    expression: Any,
    scene: _refexp.Scene,
    model: Model | None,
    sigma: float,
    margin: float,
    frame: str,
) -> tuple[Parsed, Resolution]:
    """What a listener makes of ``expression`` in a prepared scene (`refexp.Scene`)."""
    shown = [_norm(v) for v in scene.labels]
    said = parse(expression, shown)

    def members(name: str) -> list[int]:
        return [i for i, v in enumerate(shown) if v == name]

    clauses = [(list(rels), members(ref)) for rels, ref in said.clauses]
    referent, score, lead, scores = scene.listen(
        None if model is None else model._core,
        members(said.target_label),
        clauses,
        said.position,
        sigma,
        margin,
        frame,
    )
    return said, Resolution(referent, score, referent is None, dict(scores), lead)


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
    frame: str = "camera",
    depth: Any = None,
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
        frame: whose left and front the words mean: ``"camera"`` or ``"facing"`` (a person
            facing the camera), as for `refexp.describe`.
        depth: optional (N,) depth per object in metres, as for `refexp.describe`.
    """
    judge = model if model is not None else Model.default()
    return _hear(
        expression, boxes, labels, judge, sigma, margin, image_size, box_format, frame, depth
    )[1]


def resolve_strict(
    expression: Any,
    boxes: Any,
    labels: Any,
    *,
    image_size: tuple[float, float] | None = None,
    box_format: str = "xyxy",
    frame: str = "camera",
    depth: Any = None,
) -> Resolution:
    """Which object `expression` means by the paper's geometric rules: clear only when exactly
    one object of the target's class has every relation said to some object of the reference's
    class (for a position: when that rank's object stands clearly apart). With ``depth``, in
    front of / behind follow the depth rule."""
    return _hear(
        expression, boxes, labels, None, DEFAULT_SIGMA, 0.0, image_size, box_format, frame, depth
    )[1]


def decide(scores: dict[int, float], margin: float) -> Resolution:
    """A listener's verdict on per-object scores: the best one, unless the runner-up scores
    at least ``(1 - margin)`` of it (the rule both listeners and the checked speaker use)."""
    referent, score, lead, _ = _refexp.decide(list(scores.items()), margin)
    return Resolution(referent, score, referent is None, dict(scores), lead)


@dataclass(frozen=True)
class Clarification:
    """What to ask back when a person's words are unclear.

    Attributes:
        question: "Do you mean the cup on the left or the cup to the right of the laptop?",
            or None when the words are clear (then ``candidates`` is the one referent).
        candidates: the objects the words leave open, best first.
        expressions: the speaker's words for each candidate, in the same order.
        resolution: what the listener made of the words.
    """

    question: str | None
    candidates: tuple[int, ...]
    expressions: tuple[Any, ...]
    resolution: Resolution


def clarify(
    expression: Any,
    boxes: Any,
    labels: Any,
    *,
    image_size: tuple[float, float] | None = None,
    box_format: str = "xyxy",
    model: Model | None = None,
    sigma: float = DEFAULT_SIGMA,
    margin: float = DEFAULT_MARGIN,
    frame: str = "camera",
    personal: bool = False,
    depth: Any = None,
) -> Clarification:
    """Ask back when `resolve` finds ``expression`` unclear: a question that names each
    candidate by the checked speaker's unambiguous words for it.

    The candidates are the objects of the class said whose soft score reaches ``(1 -
    margin)`` of the best (the ones the listener cannot tell apart); when nothing fits the
    words at all, every object of the class. When the scene has no object of the class, the
    question says so and there are no candidates. The same ``model`` listens and speaks
    (default: the bundled model); ``frame``, ``personal`` and ``depth`` apply to both.
    """
    judge = model if model is not None else Model.default()
    said, heard = _hear(
        expression, boxes, labels, judge, sigma, margin, image_size, box_format, frame, depth
    )
    if not heard.unclear and heard.referent is not None:
        return Clarification(None, (heard.referent,), (), heard)
    if not heard.scores:
        return Clarification(
            f"I don't see {_article(said.target_label)} {said.target_label}. "
            "Which object do you mean?",
            (),
            (),
            heard,
        )
    best = max(heard.scores.values())
    open_ = [i for i, v in heard.scores.items() if best <= 0.0 or v >= (1.0 - margin) * best]
    open_.sort(key=lambda i: (-heard.scores[i], i))
    every = describe_all(
        boxes,
        labels,
        image_size=image_size,
        box_format=box_format,
        model=judge,
        sigma=sigma,
        frame=frame,
        personal=personal,
        depth=depth,
    )
    exprs = tuple(every[i] for i in open_)
    words = [e.text for e in exprs]
    listed = words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]
    return Clarification(f"Do you mean {listed}?", tuple(open_), exprs, heard)


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"
