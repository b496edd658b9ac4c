"""The listener's side: which object does "hand me the cup next to the laptop" mean?

A robot needs both directions. It describes its own choice with `describe`. When a person
speaks, it needs to know which object they mean, or what to ask back. `resolve` answers in the
manner of a person reading the scene (the soft listener), `resolve_strict` by the written
rules, and `clarify` turns an unclear answer into a question.

They understand what people say, not only refexp's own sentences (`docs/grammar.md` lists
every wording and its rule): the referring phrase inside an utterance ("please give me the
cup on the left"), plurals ("the cups"), positions ("the left cup", "the middle cup", "the
second cup from the left", "the last cup on the right"), the six relations in their common
wordings ("left of", "under", "at the back of"), "next to" / "near" / "beside", "nearest to",
"far from", "between the book and the plate", "nearest to you" / "closest to me", and nested
references ("the cup to the left of the book on the right"). Case, punctuation and extra
spaces do not matter; unknown words (colours, materials) are ignored and listed.

Text is data: no string raises. Empty, huge (cut at ``MAX_UTTERANCE_CHARS``), binary or of
another language, every utterance gets an answer, unclear with a `Resolution.reason`:

* ``"ambiguous"``: several objects fit about equally (or a plural was said);
* ``"nothing fits"``: no object fits the words (the best score is below the floor ``MIN_FIT``
  of relation presence, or no object fits the rules);
* ``"not seen"``: the words name a class the scene does not have (`Resolution.missing`, with
  the nearest label as `Resolution.suggestion` when one is close);
* ``"no object"``: no word for an object was heard at all.

Whose words: a person's by default; an `Expression` is the robot's own (``said_by="robot"``).
With ``frame="facing"`` the person faces the camera: "the left cup" and "on my left" are the
person's left, "your left" is the robot's, "nearest to me" is nearest to the person (across
the table: farthest from the camera). ``view="table"`` reads the image's vertical axis as
depth, as the speaker says it. With ``depth`` (metres per object) depth decides "in front of",
"behind", "front", "back" and "nearest to you".

How they score each object o of the class said: soft, a relation scores ``max_v prod_REL
P(REL | o, v) * exp(-d(o, v) / sigma)`` over the objects v the reference means, P from a
model's RPN; positions, proximity and "between" by their written rules, softened by
distance; qualifiers multiply. Strict: 1 when every qualifier's rule holds, else 0. The best
object is the referent unless the runner-up reaches ``(1 - min_lead)`` of it, or nothing
scores. Labels match by their class key (`refexp.label_key`): "Cup", "cup" and "CUP" are one
class.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from . import _refexp
from ._convert import scene_args, unpack
from .model import Model, compiled
from .options import Options, split
from .phrase import MAX_UTTERANCE_CHARS, Parsed, Phrase, Qualifier, parse, text_of

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from .options import Keywords

__all__ = [
    "AMBIGUOUS",
    "DEFAULT_LISTEN_LEAD",
    "DEFAULT_MARGIN",
    "DEFAULT_SIGMA",
    "MAX_UTTERANCE_CHARS",
    "MIN_FIT",
    "NOTHING_FITS",
    "NOT_SEEN",
    "NO_OBJECT",
    "POSITION_GAP",
    "Clarification",
    "Parsed",
    "Phrase",
    "Qualifier",
    "Resolution",
    "clarify",
    "decide",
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
#: Why an answer is unclear (`Resolution.reason`).
AMBIGUOUS = "ambiguous"
NOTHING_FITS = "nothing fits"
NOT_SEEN = "not seen"
NO_OBJECT = "no object"


@dataclass(frozen=True)
class Resolution:
    """What a listener understood.

    Attributes:
        referent: index of the object meant, or None when unclear.
        score: the best score.
        unclear: True when the listener cannot tell.
        scores: the score of every candidate (the objects of the class said), by index.
        lead: ``(best - second) / best``: how clearly the best one wins (0 when nothing
            scores).
        reason: None when clear; else ``"ambiguous"``, ``"nothing fits"``, ``"not seen"``
            or ``"no object"`` (see the module docs).
        understood: what the words say of the object (`Phrase`: class, form, relations,
            references, qualifiers), for logging and explaining; None from `decide`.
        said: the words as understood, said back plainly: "please hand me the red cup
            behind the laptop" is "the cup behind the laptop".
        ignored: words the listener did not know, in order ("red", "ceramic").
        missing: the class said that the scene does not have (for ``"not seen"``).
        suggestion: the scene's label nearest to ``missing``, when one is close ("cupz" ->
            "cup").
        truncated: the words were longer than ``MAX_UTTERANCE_CHARS`` and were cut.
    """

    referent: int | None
    score: float
    unclear: bool
    scores: dict[int, float] = field(default_factory=dict)
    lead: float = 0.0
    reason: str | None = None
    said: str = ""
    ignored: tuple[str, ...] = ()
    missing: str | None = None
    suggestion: str | None = None
    truncated: bool = False
    #: The understood phrase as the engine's JSON, decoded on first use of ``understood``.
    phrase_json: str | None = field(default=None, repr=False)

    @property
    def understood(self) -> Phrase | None:
        """What the words say of the object (see the class docs)."""
        return None if self.phrase_json is None else _phrase_of(self.phrase_json)

    @property
    def form(self) -> str | None:
        """The form of the words understood (`Phrase.form`)."""
        return None if self.understood is None else self.understood.form


def _scene(boxes: Any, labels: Any, scene: dict[str, Any]) -> _refexp.Scene:
    """The compiled scene of a listener's call (boxes may be a `refexp.Detections`)."""
    boxes, labels, _ = unpack(boxes, labels, None, scene)
    return _refexp.Scene(*scene_args(boxes, labels, scene))


def hear(
    words: Any, scene: _refexp.Scene, model: Model | None, options: Options,
    said_by: str | None = None,
) -> Resolution:  # fmt: skip
    """What a listener makes of ``words`` in a prepared scene: the soft listener with
    ``model``'s RPN, or the strict one when ``model`` is None."""
    if not isinstance(words, _refexp.Expression):  # an Expression is the robot's own words
        words = text_of(words)
    core = None if model is None else model._core
    d = scene.resolve(core, words, options, said_by)
    return Resolution(
        d["referent"],
        d["score"],
        d["referent"] is None,
        dict(d["scores"]),
        d["lead"],
        d["reason"],
        d["said"],
        tuple(d["ignored"]),
        d["missing"],
        d["suggestion"],
        d["truncated"],
        d["phrase"],
    )


@functools.lru_cache(maxsize=4096)
def _phrase_of(text: str) -> Phrase:
    """A `Phrase` from the engine's JSON (phrases are immutable, so they are shared)."""
    return Phrase._from_json(json.loads(text))


def resolve(
    words: Any, boxes: Any, labels: Any = None, *, model: Model | None = None,
    options: Options | None = None, said_by: str | None = None, **kwargs: Unpack[Keywords],
) -> Resolution:  # fmt: skip
    """Which object ``words`` mean (the soft listener; see the module docs).

    Args:
        words: what was said: a string ("hand me the cup next to the laptop"), bytes (read as
            UTF-8) or a `refexp.Expression`. No text raises: unclear words get a reason.
        boxes, labels: the scene, and its keywords (``image_size``, ``box_format``,
            ``names``, ``depth``), as for `refexp.describe`; ``boxes`` may be a
            `refexp.Detections`.
        model: whose RPN judges P(REL | o, v). The default is the bundled model,
            ``Model.default()``, which is also ``describe``'s default speaker: to judge a
            model's own words fairly, pass a model with other weights (``refexp eval``
            refuses a judge with the speaker's ``content_hash``).
        said_by: ``"person"`` (the default for text) or ``"robot"`` (the default for an
            `Expression`): who "me" and "you" are.
        options, and the settings as keywords (`refexp.Options`): ``sigma`` (distance scale;
            larger trusts far references more), ``min_lead`` (the lead the best object needs
            for a clear answer; default ``DEFAULT_LISTEN_LEAD``, 0.1), ``frame`` (whose left
            and front the words mean: ``"camera"`` or ``"facing"``, a person facing the
            camera), ``view`` (``"image"`` or ``"table"``).

    Raises:
        InputError: an invalid scene or option (never for the words).
    """
    opts, scene = split(kwargs, options, "resolve")
    judge = model if model is not None else Model.default()
    return hear(words, _scene(boxes, labels, scene), judge, opts, said_by)


def resolve_strict(
    words: Any, boxes: Any, labels: Any = None, *, options: Options | None = None,
    said_by: str | None = None, **kwargs: Unpack[Keywords],
) -> Resolution:  # fmt: skip
    """Which object ``words`` mean by the written rules alone: clear only when exactly one
    object of the class said passes every qualifier's rule (a relation: the paper's rule to
    some object the reference means; a position: that rank's object stands clearly apart;
    ``docs/grammar.md`` has each rule). Arguments as for `resolve`."""
    opts, scene = split(kwargs, options, "resolve_strict")
    return hear(words, _scene(boxes, labels, scene), None, opts, said_by)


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
        question: "Do you mean the left cup or the cup next to the laptop?",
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
    words: Any, boxes: Any, labels: Any = None, *, model: Model | None = None,
    options: Options | None = None, said_by: str | None = None, **kwargs: Unpack[Keywords],
) -> Clarification:  # fmt: skip
    """Ask back when `resolve` finds ``words`` unclear: a question that names each
    candidate by the checked speaker's unambiguous words for it.

    * Several objects fit about equally: "Do you mean the left cup or the cup next to the
      laptop?", the candidates being those whose soft score reaches
      ``(1 - min_lead)`` of the best (every object of the class for a plural).
    * Nothing fits the words: "I don't see a cup behind the laptop. Do you mean ...?",
      naming every object of the class.
    * The scene has no object of the class: "I don't see a mug. Which object do you mean?";
      with a close label, "I don't see a cupz. Do you mean the left cup or ...?".
      A reference the scene lacks ("the banana next to the mug") names the bananas.
    * No object heard: "Which object do you mean? I see a cup, a book and a laptop."

    The same ``model`` listens and speaks (default: the bundled model); the settings (as for
    `resolve`: ``frame``, ``personal``, ``view``, ``sigma``, ...) and ``depth`` apply to both.
    """
    opts, scene = split(kwargs, options, "clarify")
    judge = model if model is not None else Model.default()
    prepared = _scene(boxes, labels, dict(scene))
    heard = hear(words, prepared, judge, opts, said_by)
    if heard.referent is not None:
        return Clarification(None, (heard.referent,), (), heard)
    keys = prepared.keys
    if heard.reason == NO_OBJECT:
        seen = _listed([_a(lab) for lab in dict.fromkeys(prepared.labels)], "and")
        return Clarification(f"Which object do you mean? I see {seen}.", (), (), heard)
    if heard.reason == NOT_SEEN:
        said = heard.missing or ""
        if heard.understood is not None and heard.understood.label == heard.missing:
            # The object's own class is missing: name the close label's objects, if any.
            near = heard.suggestion
            open_ = tuple(i for i, k in enumerate(keys) if near is not None and k == near)
        else:
            open_ = tuple(sorted(heard.scores))
        if not open_:
            return Clarification(
                f"I don't see {_a(said)}. Which object do you mean?", (), (), heard
            )
        exprs = _words_for(prepared, judge, opts, open_)
        listed = _listed([e.text for e in exprs], "or")
        return Clarification(f"I don't see {_a(said)}. Do you mean {listed}?", open_, exprs, heard)
    lead = opts.min_lead if opts.min_lead is not None else DEFAULT_LISTEN_LEAD
    order = sorted(heard.scores, key=lambda i: (-heard.scores[i], i))
    if heard.reason == AMBIGUOUS and heard.score > 0:
        close = [i for i in order if heard.scores[i] >= (1.0 - lead) * heard.score]
        plural = heard.understood is not None and heard.understood.plural
        open_ = tuple(order if plural or len(close) < 2 else close)
    else:
        open_ = tuple(order)
    exprs = _words_for(prepared, judge, opts, open_)
    listed = _listed([e.text for e in exprs], "or")
    if heard.reason == NOTHING_FITS:
        return Clarification(
            f"I don't see {_a(_unarticled(heard.said))}. Do you mean {listed}?",
            open_,
            exprs,
            heard,
        )
    return Clarification(f"Do you mean {listed}?", open_, exprs, heard)


def _words_for(
    scene: _refexp.Scene, model: Model, opts: Options, objects: tuple[int, ...]
) -> tuple[Any, ...]:
    """The checked speaker's words for each object (with the call's view)."""
    speaking = opts.replace(method="checked")
    return tuple(scene.describe(compiled(model), i, speaking) for i in objects)


def _unarticled(words: str) -> str:
    """Words without their leading "the": "cup behind the laptop"."""
    return words[4:] if words.startswith("the ") else words


def _a(word: str) -> str:
    """``word`` with its indefinite article: "a cup", "an apple"; none for a plural-only
    name ("scissors", "glasses"; not "bus" or "glass")."""
    w = word.lower()
    if w.endswith("s") and not w.endswith(("ss", "us", "is")):
        return word
    return f"{'an' if w[:1] in 'aeiou' else 'a'} {word}"


def _listed(items: list[str], last: str) -> str:
    """ "a, b or c"."""
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + f" {last} " + items[-1]
