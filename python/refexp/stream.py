"""The robot loop: a stateful speaker whose words for an object stay put across frames.

``refexp.describe`` starts from scratch on every frame, so the words for one cup can flip
between "left of the laptop" and "in front of the plate" as the detector's boxes jitter.
A `Speaker` keeps the words it said for each tracked object and says them again while they
still pass the listener check with a lead of at least ``hold_margin`` (below the speaking
``margin``: hysteresis). It changes them only when they become wrong or too unclear
(``continuity == "replaced"``) or when a much better expression (a more natural form, or a
soft lead wider by ``better_by``) has been the fresh choice for ``switch_after`` frames in a
row (``"improved"``).

Tracks: pass ``track_ids`` from your tracker (one id per object, on every frame), or let the
speaker match each object to the previous frame's object of the same label with the highest
IoU (at least ``min_iou``, greedily from the highest IoU down, one-to-one). An object the
detector misses is remembered at its last box for ``memory`` frames, since people still see
it: it stays a possible reference and a distractor. Remembered objects come after the
frame's own, so an index ``>= len(boxes)`` in an expression names one of them;
``speaker.track_ids`` lists the ids of both.

Calling ``describe`` again on the same frame (the same boxes, labels, depths and ids), for
example for several targets, does not advance the tracks. A speaker is thread-safe (calls
take a lock), but one speaker follows one stream: give each camera its own.
"""

from __future__ import annotations

from typing import Any

from . import _refexp
from ._convert import as_array
from ._refexp import DEFAULT_CHECK_MARGIN, DEFAULT_SIGMA, Expression
from .api import Names, _core, _unpack
from .errors import InputError
from .model import Model

__all__ = ["Speaker"]


class Speaker:
    """A speaker for a stream of frames (see the module docs).

    Args:
        model, method, threshold, sigma, margin, frame, personal: as for `refexp.describe`;
            the defaults of every ``describe`` call.
        hold_margin: the soft lead the previous words must keep to be said again.
        switch_after: frames a much better expression must hold before the words change.
        better_by: how much wider a fresh expression's soft lead must be to count as much
            better (a more natural form always does).
        min_iou: smallest IoU that matches an object to the previous frame's (without
            track ids).
        memory: frames an object missed by the detector is remembered.

    Example::

        speaker = refexp.Speaker()
        for boxes, labels, ids in frames:
            e = speaker.describe(boxes, labels, target, track_ids=ids)
            if not e.kept:
                say(e.text)
    """

    def __init__(
        self,
        *,
        model: Model | None = None,
        method: str = "checked",
        threshold: float = 0.5,
        sigma: float = DEFAULT_SIGMA,
        margin: float = DEFAULT_CHECK_MARGIN,
        frame: str = "camera",
        personal: bool = False,
        hold_margin: float = 0.1,
        switch_after: int = 5,
        better_by: float = 0.3,
        min_iou: float = 0.3,
        memory: int = 5,
    ) -> None:
        if switch_after < 1 or memory < 0:
            raise InputError(
                f"switch_after must be >= 1 and memory >= 0, got {switch_after}, {memory}"
            )
        self._core = _refexp.Speaker(hold_margin, switch_after, better_by, min_iou, memory)
        self._model = model
        self._say = (method, threshold, sigma, margin, frame, personal)

    def describe(
        self,
        boxes: Any,
        labels: Any = None,
        target: int | None = None,
        *,
        track_ids: Any = None,
        depth: Any = None,
        image_size: tuple[float, float] | None = None,
        box_format: str = "xyxy",
        names: Names = None,
        **options: Any,
    ) -> Expression:
        """Describe object ``target`` of this frame; ``expr.continuity`` says whether the
        words were kept ("kept") or why they changed ("new", "replaced", "improved").

        ``options`` override the speaker's defaults for this call: ``method``, ``threshold``,
        ``sigma``, ``margin``, ``frame``, ``personal``. ``boxes`` may be a
        ``refexp.detect.Detections`` (then ``describe(dets, target)``).
        """
        boxes, labels, target, image_size = _unpack(boxes, labels, target, image_size)
        if target is None:
            raise InputError("describe needs the target index")
        unknown = sorted(set(options) - set(_SAY))
        if unknown:
            raise InputError(f"unknown options {unknown}; known: {', '.join(_SAY)}")
        say = self._say
        if options:
            say = tuple(options.get(k, v) for k, v in zip(_SAY, say))
        ids = None if track_ids is None else as_array(track_ids)
        return self._core.describe(
            _core(self._model),
            as_array(boxes),
            as_array(labels),
            target,
            say,
            ids,
            image_size,
            box_format,
            names,
            None if depth is None else as_array(depth),
        )

    @property
    def track_ids(self) -> list[int]:
        """Track ids of the last frame's objects, then of the objects it remembers."""
        return self._core.track_ids()

    def reset(self) -> None:
        """Forget every track and every word said (a new stream)."""
        self._core.reset()


_SAY = ("method", "threshold", "sigma", "margin", "frame", "personal")
