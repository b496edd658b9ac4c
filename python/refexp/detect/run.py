"""`detect`: an image through a detector named by a path, "maskrcnn" or the environment."""

from __future__ import annotations

import os
from typing import Any

from ..errors import DetectorError, InputError
from .types import DEFAULT_SCORE_THRESHOLD, OVERLAP_IOU, Detections

__all__ = ["OVERLAP_IOU", "detect"]


def detect(
    image: Any,
    detector: Any = None,
    score_threshold: float | None = None,
    *,
    keep_overlaps: bool = False,
) -> Detections:
    """Detects objects in `image` (a path, Pillow image or array).

    `detector` is a callable (an `OnnxDetector` or `TorchvisionDetector`), a path to an .onnx
    file, or "maskrcnn" (torchvision's Mask R-CNN). None uses the environment variable
    `REFEXP_DETECTOR` (same values). One object reported under two classes (boxes overlapping
    by IoU above `OVERLAP_IOU`, 0.7) is kept once, with the higher score, unless
    `keep_overlaps`."""
    det = detector if detector is not None else os.environ.get("REFEXP_DETECTOR")
    if det is None:
        raise InputError(
            "no detector: pass detector=PATH.onnx or 'maskrcnn', or set REFEXP_DETECTOR"
        )
    if isinstance(det, (str, os.PathLike)):
        th = DEFAULT_SCORE_THRESHOLD if score_threshold is None else score_threshold
        if str(det) == "maskrcnn":
            from .torchvision import TorchvisionDetector

            det = TorchvisionDetector(score_threshold=th)
        else:
            from .onnx import OnnxDetector

            det = OnnxDetector(det, score_threshold=th)
    if score_threshold is not None and not 0.0 <= score_threshold <= 1.0:
        raise InputError(f"score_threshold must be in [0, 1], got {score_threshold!r}")
    result = det(image)
    if not isinstance(result, Detections):
        raise DetectorError("the detector must return refexp.detect.Detections")
    return result if keep_overlaps else result.suppress_overlaps()
