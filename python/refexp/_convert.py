"""Input conversion shared by the public functions: torch tensors become numpy arrays without
importing torch; a `refexp.Detections` in the boxes' place; the compiled scene's arguments."""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from .errors import InputError


def as_array(x: Any, keep_lists: bool = False) -> Any:
    """numpy arrays pass through; torch tensors (anything with ``detach`` and ``cpu``) are
    copied to host numpy; other array-likes pass through for the core to convert (or, with
    ``keep_lists``, are returned as a list)."""
    if type(x) is np.ndarray:
        return x.tolist() if keep_lists else x
    if hasattr(x, "detach") and hasattr(x, "cpu") and hasattr(x, "numpy"):
        x = x.detach().cpu().numpy()
    if keep_lists:
        if isinstance(x, (str, bytes)):
            return [x]
        if isinstance(x, np.ndarray):
            return x.reshape(-1).tolist()
        try:
            return list(x)
        except TypeError:
            return [x]
    return x


def to_xyxy(boxes: Any, box_format: str) -> np.ndarray:
    """(N, 4) float64 corner boxes from ``xyxy``, ``xywh`` or ``cxcywh`` boxes."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4).copy()
    if box_format == "xywh":
        b[:, 2:] += b[:, :2]
    elif box_format == "cxcywh":
        half = b[:, 2:] / 2
        b = np.concatenate([b[:, :2] - half, b[:, :2] + half], 1)
    elif box_format != "xyxy":
        raise InputError(f"box_format must be 'xyxy', 'xywh' or 'cxcywh', got {box_format!r}")
    return b


def ious(boxes: Any, box: Any) -> np.ndarray:
    """Intersection over union of each xyxy box in ``boxes`` with the xyxy ``box`` (0 where
    both are empty)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    q = np.asarray(box, dtype=np.float64).reshape(4)
    iw = np.clip(np.minimum(b[:, 2], q[2]) - np.maximum(b[:, 0], q[0]), 0, None)
    ih = np.clip(np.minimum(b[:, 3], q[3]) - np.maximum(b[:, 1], q[1]), 0, None)
    inter = iw * ih
    union = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]) + (q[2] - q[0]) * (q[3] - q[1]) - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def unpack(boxes: Any, labels: Any, target: Any, scene: dict[str, Any]) -> tuple[Any, Any, Any]:
    """Detections in the boxes' place (``describe(dets, t)``: its labels and image size come
    with it; the target may stand where the labels would)."""
    # A Detections exists only once refexp.detect is imported: no import needed to check.
    detect = sys.modules.get("refexp.detect.types")
    if detect is not None and isinstance(boxes, detect.Detections):
        if target is None and labels is not None and not isinstance(labels, (list, tuple)):
            target, labels = labels, None
        if labels is not None:
            raise InputError("with Detections, pass describe(dets, t): labels come from them")
        if scene.get("image_size") is None:
            scene["image_size"] = boxes.image_size
        return boxes.boxes, boxes.labels, target
    if labels is None:
        raise InputError("labels are missing: describe(boxes, labels, target)")
    return boxes, labels, target


def scene_args(boxes: Any, labels: Any, scene: dict[str, Any]) -> tuple[Any, ...]:
    """The compiled scene constructor's arguments: boxes, labels, image_size, box_format,
    names, depth."""
    depth = scene.get("depth")
    return (
        as_array(boxes),
        as_array(labels),
        scene.get("image_size"),
        scene.get("box_format", "xyxy"),
        scene.get("names"),
        None if depth is None else as_array(depth),
    )
