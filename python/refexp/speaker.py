"""The robot loop: a stateful speaker whose words for an object stay put across frames.

``refexp.describe`` starts from scratch on every frame, so the words for one cup can flip
between "left of the laptop" and "in front of the plate" as the detector's boxes jitter.
A `Speaker` keeps the words it said for each tracked object and says them again while they
still pass the listener check: the soft listener with a lead of at least ``hold_lead`` (below
the speaking ``min_lead``: hysteresis), and the strict listener picking the target alone, on
every frame. It changes them only when they become wrong or too unclear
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

Every call is a new frame: tracks age, and a still scene forgets what left it. To describe
several objects of one frame, pass the same ``frame_id`` (a sequence number or a time stamp)
with each call: a call whose ``frame_id`` equals the previous call's is the same frame, does
not advance the tracks, and must have the same input. The target is an index into the
frame, or ``target_track=`` a track id: an object the detector missed in this frame but the
speaker remembers can still be described.

A speaker is thread-safe (calls take a lock, with the GIL released), but one speaker follows
one stream: give each camera its own.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any

from . import _refexp
from ._convert import as_array, scene_args, unpack
from ._refexp import Expression
from .model import Model, compiled
from .options import Options, split

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from .options import Keywords

__all__ = ["Speaker"]


class Speaker:
    """A speaker for a stream of frames (see the module docs).

    Args:
        model: the networks (default ``Model.default()``).
        options, and the settings as keywords (`refexp.Options`): the defaults of every
            ``describe`` call.
        hold_lead: the soft lead the previous words must keep to be said again (0.1).
        switch_after: frames a much better expression must hold before the words change.
        better_by: how much wider a fresh expression's soft lead must be to count as much
            better (a more natural form always does).
        min_iou: smallest IoU that matches an object to the previous frame's (without
            track ids).
        memory: frames an object missed by the detector is remembered.

    Example::

        speaker = refexp.Speaker()
        for frame, (boxes, labels, ids) in enumerate(frames):
            e = speaker.describe(boxes, labels, target, track_ids=ids, frame_id=frame)
            if not e.kept:
                say(e.text)
    """

    def __init__(
        self,
        *,
        model: Model | None = None,
        options: Options | None = None,
        hold_lead: float = 0.1,
        switch_after: int = 10,
        better_by: float = 0.3,
        min_iou: float = 0.3,
        memory: int = 5,
        **settings: Any,
    ) -> None:
        if "hold_margin" in settings:
            warnings.warn(
                "hold_margin= is deprecated; use hold_lead= (the same setting)",
                DeprecationWarning,
                stacklevel=2,
            )
            hold_lead = settings.pop("hold_margin")
        self._options, _ = split(settings, options, "Speaker", scene=False)
        self._core = _refexp.Speaker(hold_lead, switch_after, better_by, min_iou, memory)
        self._model = model

    def describe(
        self,
        boxes: Any,
        labels: Any = None,
        target: int | None = None,
        *,
        target_track: int | None = None,
        track_ids: Any = None,
        frame_id: Any = None,
        options: Options | None = None,
        **kwargs: Unpack[Keywords],
    ) -> Expression:
        """Describe object ``target`` (an index) or ``target_track`` (a track id) of this
        frame; ``expr.continuity`` says whether the words were kept ("kept") or why they
        changed ("new", "replaced", "improved").

        ``frame_id`` (any value: a sequence number, a time stamp) marks the frame: a call with
        the previous call's ``frame_id`` is the same frame. The scene's keywords are those of
        `refexp.describe`; the settings override the speaker's for this call. ``boxes`` may
        be a `refexp.Detections` (then ``describe(dets, target)``).
        """
        opts, scene = split(kwargs, options or self._options, "Speaker.describe")
        boxes, labels, target = unpack(boxes, labels, target, scene)
        return self._core.describe(
            compiled(self._model, opts),
            _refexp.Scene(*scene_args(boxes, labels, scene)),
            target,
            opts,
            None if track_ids is None else as_array(track_ids),
            None if frame_id is None else repr(frame_id),
            target_track,
        )

    @property
    def track_ids(self) -> list[int]:
        """Track ids of the last frame's objects, then of the objects it remembers."""
        return self._core.track_ids()

    def reset(self) -> None:
        """Forget every track and every word said (a new stream)."""
        self._core.reset()
