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
* a relation fits a reference only with a presence of at least ``MIN_FIT`` (0.1); below it the
  reference adds nothing, so words that no object fits score 0 everywhere and pick no object;
* the best object is the referent, unless the runner-up scores at least ``(1 - min_lead)`` of
  it (then the words are ambiguous), or nothing scores (then nothing fits the words).
  ``lead`` is ``(best - second) / best``; ``reason`` says why an answer is unclear.

Labels match by their class key (`refexp.label_key`): Unicode case, white space and
underscores do not matter, so "Cup", "cup" and "CUP" are one class.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from . import _refexp
from ._convert import scene_args, unpack
from ._refexp import PHRASES, RELATIONS
from .errors import InputError
from .model import Model, compiled
from .options import Options, split

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from .options import Keywords

__all__ = [
    "AMBIGUOUS",
    "DEFAULT_LISTEN_LEAD",
    "DEFAULT_MARGIN",
    "DEFAULT_SIGMA",
    "MIN_FIT",
    "NOTHING_FITS",
    "NOT_SEEN",
    "POSITION_GAP",
    "SIDES",
    "Clarification",
    "Parsed",
    "Resolution",
    "clarify",
    "decide",
    "hear",
    "parse",
    "resolve",
    "resolve_strict",
]

#: Distance scale of the soft listener, in normalised image units.
DEFAULT_SIGMA: float = _refexp.DEFAULT_SIGMA
#: The listener is unsure when the runner-up scores at least (1 - min_lead) x the best.
DEFAULT_LISTEN_LEAD: float = _refexp.DEFAULT_LISTEN_LEAD
#: The old name of DEFAULT_LISTEN_LEAD.
DEFAULT_MARGIN = DEFAULT_LISTEN_LEAD
#: The smallest presence P(REL | o, v) with which a relation fits a reference at all.
MIN_FIT: float = _refexp.MIN_FIT
#: Smallest gap (in mean box sizes) the strict listener takes as a clear ordering.
POSITION_GAP: float = _refexp.POSITION_GAP
#: Why an answer is unclear (`Resolution.reason`): several objects fit about equally; nothing
#: fits the words well enough; the scene has no object of the class said.
AMBIGUOUS = "ambiguous"
NOTHING_FITS = "nothing fits"
NOT_SEEN = "not seen"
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
        reason: None when clear; else why not: ``"ambiguous"`` (several objects fit about
            equally), ``"nothing fits"`` (no object fits the words: for no reference does
            the relation have a presence of ``MIN_FIT`` or more, or no object fits the
            rules) or
            ``"not seen"`` (the scene has no object of the class said).
    """

    referent: int | None
    score: float
    unclear: bool
    scores: dict[int, float] = field(default_factory=dict)
    lead: float = 0.0
    reason: str | None = None


def _norm(text: str) -> str:
    """Text as labels are compared: case-folded, white space and underscores folded."""
    return _refexp.normalise_text(str(text))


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


def _scene(boxes: Any, labels: Any, scene: dict[str, Any]) -> _refexp.Scene:
    """The compiled scene of a listener's call (boxes may be a `refexp.Detections`)."""
    boxes, labels, _ = unpack(boxes, labels, None, scene)
    return _refexp.Scene(*scene_args(boxes, labels, scene))


def hear(
    expression: Any, scene: _refexp.Scene, model: Model | None, options: Options
) -> tuple[Parsed, Resolution]:
    """What a listener makes of ``expression`` in a prepared scene: the soft listener with
    ``model``'s RPN, or the strict one when ``model`` is None."""
    keys = scene.keys
    said = parse(expression, keys)

    def members(key: str) -> list[int]:
        return [i for i, v in enumerate(keys) if v == key]

    candidates = members(said.target_label)
    clauses = [(list(rels), members(ref)) for rels, ref in said.clauses]
    referent, score, lead, scores, fits = scene.listen(
        None if model is None else model._core, candidates, clauses, said.position, options
    )
    if not candidates:
        reason: str | None = NOT_SEEN
    elif referent is not None:
        reason = None
    else:
        reason = AMBIGUOUS if fits else NOTHING_FITS
    return said, Resolution(referent, score, referent is None, dict(scores), lead, reason)


def resolve(
    expression: Any, boxes: Any, labels: Any = None, *, model: Model | None = None,
    options: Options | None = None, **kwargs: Unpack[Keywords],
) -> Resolution:  # fmt: skip
    """Which object `expression` means (the soft listener; see the module docs).

    Args:
        expression: a `refexp.Expression` or a string such as "the cup behind the book".
        boxes, labels: the scene, and its keywords (``image_size``, ``box_format``,
            ``names``, ``depth``), as for `refexp.describe`; ``boxes`` may be a
            `refexp.Detections`.
        model: whose RPN judges P(REL | o, v). The default is the bundled model,
            ``Model.default()``, which is also ``describe``'s default speaker: to judge a
            model's own words fairly, pass a model with other weights (``refexp eval``
            refuses a judge with the speaker's ``content_hash``).
        options, and the settings as keywords (`refexp.Options`): ``sigma`` (distance scale;
            larger trusts far references more), ``min_lead`` (the lead the best object needs
            for a clear answer; default ``DEFAULT_LISTEN_LEAD``, 0.1), ``frame`` (whose left
            and front the words mean: ``"camera"`` or ``"facing"``, a person facing the
            camera).
    """
    opts, scene = split(kwargs, options, "resolve")
    judge = model if model is not None else Model.default()
    return hear(expression, _scene(boxes, labels, scene), judge, opts)[1]


def resolve_strict(
    expression: Any, boxes: Any, labels: Any = None, *, options: Options | None = None,
    **kwargs: Unpack[Keywords],
) -> Resolution:  # fmt: skip
    """Which object `expression` means by the paper's geometric rules: clear only when exactly
    one object of the target's class has every relation said to some object of the reference's
    class (for a position: when that rank's object stands clearly apart). With ``depth``, in
    front of / behind follow the depth rule. Arguments as for `resolve`."""
    opts, scene = split(kwargs, options, "resolve_strict")
    return hear(expression, _scene(boxes, labels, scene), None, opts.replace(min_lead=0.0))[1]


def decide(scores: dict[int, float], min_lead: float) -> Resolution:
    """A listener's verdict on per-object scores: the best one, unless the runner-up scores
    at least ``(1 - min_lead)`` of it, or nothing scores (the rule both listeners and the
    checked speaker use)."""
    referent, score, lead, _, fits = _refexp.decide(list(scores.items()), min_lead)
    reason = None if referent is not None else (AMBIGUOUS if fits else NOTHING_FITS)
    return Resolution(referent, score, referent is None, dict(scores), lead, reason)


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
    expression: Any, boxes: Any, labels: Any = None, *, model: Model | None = None,
    options: Options | None = None, **kwargs: Unpack[Keywords],
) -> Clarification:  # fmt: skip
    """Ask back when `resolve` finds ``expression`` unclear: a question that names each
    candidate by the checked speaker's unambiguous words for it.

    * Several objects fit about equally: "Do you mean the cup on the left or the cup to the
      right of the laptop?", the candidates being those whose soft score reaches
      ``(1 - min_lead)`` of the best.
    * Nothing fits the words: "I don't see a cup behind the laptop. Do you mean ...?",
      naming every object of the class.
    * The scene has no object of the class: "I don't see an apple. Which object do you
      mean?", with no candidates.

    The same ``model`` listens and speaks (default: the bundled model); the settings (as for
    `resolve`: ``frame``, ``personal``, ``sigma``, ...) and ``depth`` apply to both.
    """
    opts, scene = split(kwargs, options, "clarify")
    judge = model if model is not None else Model.default()
    prepared = _scene(boxes, labels, dict(scene))
    said, heard = hear(expression, prepared, judge, opts)
    if heard.referent is not None:
        return Clarification(None, (heard.referent,), (), heard)
    if heard.reason == NOT_SEEN:
        return Clarification(
            f"I don't see {_article(said.target_label)} {said.target_label}. "
            "Which object do you mean?",
            (),
            (),
            heard,
        )
    lead = opts.min_lead if opts.min_lead is not None else DEFAULT_LISTEN_LEAD
    best = max(heard.scores.values())
    if heard.reason == NOTHING_FITS:
        open_ = sorted(heard.scores, key=lambda i: (-heard.scores[i], i))
    else:
        open_ = [i for i, v in heard.scores.items() if v >= (1.0 - lead) * best]
        open_.sort(key=lambda i: (-heard.scores[i], i))
    every = prepared.describe_all(compiled(judge), opts)
    exprs = tuple(every[i] for i in open_)
    words = [e.text for e in exprs]
    listed = words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]
    if heard.reason == NOTHING_FITS:
        missing = _words_of(expression)
        return Clarification(
            f"I don't see {_article(said.target_label)} {missing}. Do you mean {listed}?",
            tuple(open_),
            exprs,
            heard,
        )
    return Clarification(f"Do you mean {listed}?", tuple(open_), exprs, heard)


def _words_of(expression: Any) -> str:
    """The words of an expression without their article: "cup behind the laptop"."""
    text = expression if isinstance(expression, str) else str(getattr(expression, "text", ""))
    text = " ".join(text.split()).rstrip(".!?")
    return text[4:] if text.lower().startswith("the ") else text


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"
