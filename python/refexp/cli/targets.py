"""Choosing which object to describe: by index, class name, pixel point or box.

The point rule follows the authors' click interface: of the objects whose box contains the
point, the smallest wins (a cup on a table, not the table). Boxes and points share one
coordinate frame (pixels for detections); boxes are xyxy unless `box_format` says otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._convert import ious, to_xyxy
from .._refexp import label_key
from ..errors import InputError

__all__ = ["select_target"]


def select_target(
    boxes: Any,
    labels: Sequence[str],
    *,
    index: int | None = None,
    label: str | None = None,
    point: tuple[float, float] | None = None,
    box: Sequence[float] | None = None,
    box_format: str = "xyxy",
) -> int:
    """The index of the object meant.

    * `index`: that object (checked against the scene's size).
    * `label`: the one object of that class; several is an error that lists them, unless
      `point` picks one of them.
    * `point`: the smallest object whose box contains it (restricted to `label` if given).
    * `box`: the object with the highest IoU with it (same format as `boxes`).

    Raises:
        InputError: no rule given, no object matches, or the choice is ambiguous.
    """
    b = to_xyxy(boxes, box_format)
    n = len(b)
    if len(labels) != n:
        raise InputError(f"got {n} boxes but {len(labels)} labels")
    rules = [x is not None for x in (index, label, box)]
    if sum(rules) > 1 or (box is not None and point is not None):
        raise InputError("give one of index, label (optionally with point), point or box")
    if index is not None:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
            raise InputError(f"index must be an integer, got {index!r}")
        if not 0 <= index < n:
            raise InputError(f"index {index} is out of range for {n} objects")
        return int(index)
    candidates = list(range(n))
    if label is not None:
        key = label_key(label)
        candidates = [i for i in range(n) if label_key(labels[i]) == key]
        if not candidates:
            known = ", ".join(sorted(set(labels))) or "none"
            raise InputError(f"no object is labelled {label!r} (labels: {known})")
        if len(candidates) > 1 and point is None:
            where = "; ".join(f"{i}: [{', '.join(f'{v:.0f}' for v in b[i])}]" for i in candidates)
            raise InputError(
                f"{len(candidates)} objects are labelled {label!r} ({where}): "
                "pick one by index or by a point"
            )
        if point is None:
            return candidates[0]
    if point is not None:
        x, y = (float(v) for v in point)
        inside = [i for i in candidates if b[i, 0] <= x <= b[i, 2] and b[i, 1] <= y <= b[i, 3]]
        if not inside:
            raise InputError(
                f"no{' ' + repr(label) if label else ''} object contains point ({x:g}, {y:g})"
            )
        area = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
        return min(inside, key=lambda i: (area[i], i))
    if box is not None:
        iou = ious(b, to_xyxy([box], box_format)[0])
        if n == 0 or iou.max() <= 0:
            raise InputError("no object overlaps the given box")
        return int(np.argmax(iou))
    raise InputError("give one of index, label, point or box")
