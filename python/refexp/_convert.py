"""Input conversion shared by the public functions: torch tensors become numpy arrays without
importing torch."""

from __future__ import annotations

from typing import Any

import numpy as np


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
        from .errors import InputError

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
