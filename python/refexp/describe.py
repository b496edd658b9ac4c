"""The describe functions: ``describe``, ``describe_all`` and ``describe_batch``.

Every function takes the scene the same way: ``boxes`` ((N, 4) array-like: numpy, nested
lists or a torch tensor; or a `refexp.Detections`, whose labels and image size come with it),
``labels`` (N class names, or N integer ids with ``names=``), and the keywords

* ``image_size``: ``(width, height)`` when boxes are in pixels; without it boxes must be
  normalised to [0, 1] (up to ``COORD_TOLERANCE``);
* ``box_format``: ``"xyxy"`` (torchvision, the default), ``"xywh"`` (COCO, the paper:
  top-left corner + size) or ``"cxcywh"`` (ROS vision_msgs: centre + size);
* ``names``: for integer labels, a dict or a sequence mapping each id to a class name;
* ``depth``: optional (N,) distance of each object from the camera in metres (e.g. the
  median depth inside its box from an RGB-D camera). With it, "in front of" / "behind" come
  from depth: at least ``refexp.DEPTH_GAP`` (0.1 m) nearer / farther, and the two boxes
  overlapping left to right. NaN, infinite, zero or negative depth is an `InputError`.

and the settings of `refexp.Options` (``method``, ``threshold``, ``sigma``, ``min_lead``,
``frame``, ``personal``) as ``options=`` or as keyword shortcuts. ``model`` is the networks
(default ``Model.default()``).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

from . import _refexp
from . import model as _model
from ._convert import as_array, scene_args, unpack
from ._refexp import Expression
from .errors import InputError
from .model import Model, compiled
from .options import Options, split

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from .options import Keywords

__all__ = ["FRAMES", "METHODS", "describe", "describe_all", "describe_batch"]

#: The methods ``describe`` knows; the first is the default.
METHODS = ("checked", "learned", "krreg")

#: The frames words can be said in: the camera's, or a listener's facing the camera.
FRAMES = ("camera", "facing")


def _target(target: Any, kwargs: dict[str, Any]) -> Any:
    """``t=`` (the paper's name, still accepted as a keyword) or ``target``."""
    if "t" in kwargs:
        t = kwargs.pop("t")
        if target is not None:
            raise InputError("give the target once: describe(boxes, labels, target)")
        return t
    return target


def describe(
    boxes: Any,
    labels: Any = None,
    target: int | None = None,
    *,
    model: Model | None = None,
    options: Options | None = None,
    **kwargs: Unpack[Keywords],
) -> Expression:
    """Describe object ``target`` of a scene (see the module docs for the scene and the
    settings). ``describe(boxes, labels, t)``, as in the paper, passes it by position.

    ``method``: ``"checked"`` (the default: the speaker that checks its words with both
    listeners and says the most natural unambiguous form; ``unique`` means the check
    passed), ``"learned"`` (the paper) or ``"krreg"`` (the baseline; may say nothing, then
    ``found`` is False and ``text`` is empty). ``frame="facing"`` says the words for a
    listener who faces the camera: left and right swap, and so do in front of and behind.

    Raises:
        InputError: malformed input; the message names what was wrong.
    """
    # The call of a robot loop (boxes a list or an array, labels a list, the settings as
    # keywords alone or one `Options`) is read by the compiled module; it says None for any
    # other call, which is looked at in full below. Both ways give the same answer.
    e = _refexp.describe_plain(
        _model._default if model is None else model, options, boxes, labels, target, kwargs
    )
    if e is not None:
        return e
    target = _target(target, kwargs)  # type: ignore[arg-type]
    opts, scene = split(kwargs, options, "describe")
    boxes, labels, target = unpack(boxes, labels, target, scene)
    if target is None:
        raise InputError("describe needs the target index: describe(boxes, labels, target)")
    b, labels_in, size, box_format, names, depth = scene_args(boxes, labels, scene)
    return _refexp.describe(
        compiled(model, opts), b, labels_in, target, opts, size, box_format, names, depth
    )


def describe_all(
    boxes: Any,
    labels: Any = None,
    *,
    model: Model | None = None,
    options: Options | None = None,
    **kwargs: Unpack[Keywords],
) -> list[Expression]:
    """Describe every object of a scene (the all-pairs work is shared). Same arguments as
    :func:`describe`; ``result[t] == describe(..., t)``."""
    opts, scene = split(kwargs, options, "describe_all")
    boxes, labels, _ = unpack(boxes, labels, None, scene)
    prepared = _refexp.Scene(*scene_args(boxes, labels, scene))
    return prepared.describe_all(compiled(model, opts), opts)


def describe_batch(
    scenes: Iterable[tuple[Any, Any, int]],
    *,
    model: Model | None = None,
    options: Options | None = None,
    **kwargs: Unpack[Keywords],
) -> list[Expression]:
    """Describe many scenes in one call: ``scenes`` holds ``(boxes, labels, target)`` tuples
    (or ``(boxes, labels, target, depth)``), all with the same ``image_size``, ``box_format``
    and ``names``; result ``k`` equals ``describe(*scenes[k], ...)``.

    The scenes are spread over refexp's own thread pool (``REFEXP_NUM_THREADS`` threads, else
    one per core) with the GIL released. ``REFEXP_PARALLEL=0`` or ``set_parallel(False)``
    runs them on the calling thread. The pool is rebuilt in a child process after
    ``os.fork()``.

    Raises:
        InputError: a malformed scene; the message starts with its index (``scenes[3]: ...``).
    """
    opts, scene = split(kwargs, options, "describe_batch")
    if "depth" in scene:
        raise InputError("describe_batch takes depth per scene: (boxes, labels, target, depth)")
    # The compiled module refuses a string or a mapping for `scenes`, reads each item (a tuple
    # or list of three or four values) and gives any value but a numpy array, list, tuple, int
    # or None to `as_array` (a torch tensor is copied to host numpy).
    return _refexp.describe_batch(
        compiled(model, opts),
        scenes,
        opts,
        scene.get("image_size"),
        scene.get("box_format", "xyxy"),
        scene.get("names"),
        as_array,
    )
