"""The public describe functions: ``describe``, ``describe_all`` and ``describe_batch`` (the
package face hands them on)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Union

from . import _refexp
from ._convert import as_array
from ._refexp import DEFAULT_CHECK_MARGIN, DEFAULT_SIGMA, Expression
from .detect.types import Detections
from .errors import InputError
from .model import Model

__all__ = ["FRAMES", "METHODS", "describe", "describe_all", "describe_batch"]

#: The methods ``describe`` knows; the first is the default.
METHODS = ("checked", "learned", "krreg")

Names = Union[Mapping[int, str], Sequence[str], None]


def _unpack(boxes: Any, labels: Any, t: Any, image_size: Any) -> tuple[Any, Any, Any, Any]:
    """Detections in the boxes' place: ``describe(dets, t)`` or ``describe(dets, t=t)``."""
    if isinstance(boxes, Detections):
        if t is None and labels is not None and not isinstance(labels, (list, tuple)):
            t, labels = labels, None
        if labels is not None:
            raise InputError("with Detections, pass describe(dets, t): labels come from them")
        return boxes.boxes, boxes.labels, t, image_size or boxes.image_size
    if labels is None:
        raise InputError("labels are missing: describe(boxes, labels, t)")
    return boxes, labels, t, image_size


def _core(model: Model | None) -> _refexp.Model:
    return (model if model is not None else Model.default())._core


#: The frames words can be said in: the camera's, or a listener's facing the camera.
FRAMES = ("camera", "facing")


def describe(
    boxes: Any,
    labels: Any = None,
    t: int | None = None,
    *,
    image_size: tuple[float, float] | None = None,
    box_format: str = "xyxy",
    method: str = "checked",
    model: Model | None = None,
    names: Names = None,
    threshold: float = 0.5,
    sigma: float = DEFAULT_SIGMA,
    margin: float = DEFAULT_CHECK_MARGIN,
    frame: str = "camera",
    personal: bool = False,
    depth: Any = None,
) -> Expression:
    """Describe object ``t`` of a scene.

    Args:
        boxes: (N, 4) array-like: numpy, nested lists or a torch tensor; or a
            ``refexp.detect.Detections`` (then ``describe(dets, t)``: labels and image size
            come from it).
        labels: N class names, or N integer ids together with ``names``.
        t: index of the object to describe.
        image_size: ``(width, height)`` when boxes are in pixels; without it boxes must be
            normalised to [0, 1] (up to ``COORD_TOLERANCE``).
        box_format: ``"xyxy"`` (torchvision, default), ``"xywh"`` (COCO, the paper: top-left
            corner + size) or ``"cxcywh"`` (ROS vision_msgs: centre + size).
        method: ``"checked"`` (the default: the speaker that checks its words with both
            listeners and says the most natural unambiguous form; ``unique`` means the check
            passed), ``"learned"`` (the paper) or ``"krreg"`` (the baseline; may say nothing,
            then ``found`` is False and ``text`` is empty).
        model: the networks; default ``Model.default()``.
        names: for integer labels, a dict or a sequence mapping each id to a class name.
        threshold: RPN presence threshold T (the paper: 0.5).
        sigma, margin: the checked speaker's listener: distance scale, and the lead the soft
            listener must give the target (see ``refexp.listen``).
        frame: ``"camera"`` (the default: image-left is "left", nearer the camera is "in
            front of") or ``"facing"``, for a listener who faces the camera: left and right
            swap, and so do in front of and behind. The choice of words is the same; only
            the words turn.
        personal: positions name the listener's sides: "the cup on your left".
        depth: optional (N,) distance of each object from the camera in metres, e.g. the
            median depth inside its box from an RGB-D camera. With it, "in front of" /
            "behind" come from depth: at least ``refexp.DEPTH_GAP`` (0.1 m) nearer / farther,
            and the two boxes overlapping left to right. NaN, infinite, zero or negative
            depth is an ``InputError``.

    Raises:
        InputError: malformed input; the message names what was wrong.
    """
    boxes, labels, t, image_size = _unpack(boxes, labels, t, image_size)
    if t is None:
        raise InputError("describe needs the target index t")
    return _refexp.describe(
        _core(model),
        as_array(boxes),
        as_array(labels),
        t,
        (method, threshold, sigma, margin, frame, personal),
        image_size,
        box_format,
        names,
        None if depth is None else as_array(depth),
    )


def describe_all(
    boxes: Any,
    labels: Any = None,
    *,
    image_size: tuple[float, float] | None = None,
    box_format: str = "xyxy",
    method: str = "checked",
    model: Model | None = None,
    names: Names = None,
    threshold: float = 0.5,
    sigma: float = DEFAULT_SIGMA,
    margin: float = DEFAULT_CHECK_MARGIN,
    frame: str = "camera",
    personal: bool = False,
    depth: Any = None,
) -> list[Expression]:
    """Describe every object of a scene (the all-pairs work is shared). Same arguments as
    :func:`describe`; ``result[t] == describe(..., t)``."""
    boxes, labels, _, image_size = _unpack(boxes, labels, None, image_size)
    return _refexp.describe_all(
        _core(model),
        as_array(boxes),
        as_array(labels),
        (method, threshold, sigma, margin, frame, personal),
        image_size,
        box_format,
        names,
        None if depth is None else as_array(depth),
    )


def describe_batch(
    scenes: Iterable[tuple[Any, Any, int]],
    *,
    image_size: tuple[float, float] | None = None,
    box_format: str = "xyxy",
    method: str = "checked",
    model: Model | None = None,
    names: Names = None,
    threshold: float = 0.5,
    sigma: float = DEFAULT_SIGMA,
    margin: float = DEFAULT_CHECK_MARGIN,
    frame: str = "camera",
    personal: bool = False,
) -> list[Expression]:
    """Describe many scenes in one call: ``scenes`` holds ``(boxes, labels, target)`` tuples
    (or ``(boxes, labels, target, depth)``), all with the same ``image_size`` and
    ``box_format``; result ``k`` equals ``describe(*scenes[k], ...)``.

    The scenes are spread over refexp's own thread pool (``REFEXP_NUM_THREADS`` threads, else
    one per core) with the GIL released. ``REFEXP_PARALLEL=0`` or ``set_parallel(False)``
    runs them on the calling thread. The pool is rebuilt in a child process after
    ``os.fork()``.

    Raises:
        InputError: a malformed scene; the message starts with its index (``scenes[3]: ...``).
    """
    return _refexp.describe_batch(
        _core(model),
        [
            tuple(as_array(v) if k != 2 else v for k, v in enumerate(item))
            for item in _items(scenes)
        ],
        (method, threshold, sigma, margin, frame, personal),
        image_size,
        box_format,
        names,
    )


def _items(scenes: Any) -> list[Any]:
    if isinstance(scenes, (str, bytes, Mapping)):
        raise InputError("scenes must be a sequence of (boxes, labels, target) tuples")
    out = []
    for k, item in enumerate(scenes):
        if not isinstance(item, (tuple, list)) or len(item) not in (3, 4):
            raise InputError(
                f"scenes[{k}] must be a (boxes, labels, target) or "
                "(boxes, labels, target, depth) tuple"
            )
        out.append(item)
    return out
