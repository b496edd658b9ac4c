"""The one data type of detection: `Detections` (boxes in xyxy pixels, scores, class names,
the image size), and the score threshold every adapter and detector uses by default."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._convert import ious
from ..errors import InputError

__all__ = ["DEFAULT_SCORE_THRESHOLD", "OVERLAP_IOU", "Detections", "as_numpy", "class_names"]

#: Detections below this score are dropped, by every adapter of scored output and by both
#: detectors, unless told otherwise (the paper authors' code used 0.3).
DEFAULT_SCORE_THRESHOLD = 0.3

#: Two detections of any classes whose boxes overlap by more than this IoU are taken as one
#: object reported twice ("fork" and "spoon" for one fork): `detect` keeps the higher score
#: (`Detections.suppress_overlaps`), unless ``keep_overlaps=True``. Two real objects rarely
#: overlap this much in a table-top view.
OVERLAP_IOU = 0.7


@dataclass(frozen=True)
class Detections:
    """Detected objects of one image.

    Attributes:
        boxes: (N, 4) float32, xyxy in pixels of the original image.
        labels: N class names.
        scores: (N,) float32 confidences (1.0 where the source has none).
        image_size: (width, height) in pixels.
    """

    boxes: np.ndarray
    labels: list[str]
    scores: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    image_size: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        try:
            boxes = np.asarray(self.boxes, dtype=np.float32)
        except (TypeError, ValueError) as e:
            raise InputError(f"Detections boxes must be numbers of shape (N, 4): {e}") from e
        if boxes.size and (boxes.ndim != 2 or boxes.shape[1] != 4):
            raise InputError(f"Detections boxes must have shape (N, 4), got {boxes.shape}")
        boxes = boxes.reshape(-1, 4)
        labels = [str(v) for v in self.labels]
        scores = np.asarray(self.scores, dtype=np.float32).reshape(-1)
        if scores.size == 0 and len(labels):
            scores = np.ones(len(labels), np.float32)
        if not (len(boxes) == len(labels) == len(scores)):
            raise InputError(
                f"Detections needs as many boxes, labels and scores: got {len(boxes)}, "
                f"{len(labels)} and {len(scores)}"
            )
        w, h = (float(v) for v in self.image_size)
        if not (w > 0 and h > 0 and np.isfinite(w) and np.isfinite(h)):
            raise InputError(f"image_size must be a positive (width, height), got {(w, h)}")
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "scores", scores)
        object.__setattr__(self, "image_size", (w, h))

    def __len__(self) -> int:
        return len(self.labels)

    def select(self, keep: Any) -> Detections:
        """The detections at the indices (or boolean mask) `keep`, in that order."""
        k = np.asarray(keep)
        idx = np.arange(len(self))[k if k.dtype == bool else k.astype(int)]
        return Detections(
            self.boxes[idx], [self.labels[i] for i in idx], self.scores[idx], self.image_size
        )

    def above(self, threshold: float) -> Detections:
        """Only the detections with score >= threshold."""
        return self.select(self.scores >= threshold)

    def nms(self, iou: float = 0.5, class_agnostic: bool = False) -> Detections:
        """Greedy non-maximum suppression: drops a box that overlaps a higher-scoring one (of the
        same class unless `class_agnostic`) by IoU above `iou`. Keeps score order."""
        order = np.argsort(-self.scores, kind="stable")
        kept: list[int] = []
        for i in order:
            rivals = [k for k in kept if class_agnostic or self.labels[k] == self.labels[i]]
            if not rivals or ious(self.boxes[rivals], self.boxes[i]).max() <= iou:
                kept.append(int(i))
        return self.select(kept)

    def suppress_overlaps(self, iou: float = OVERLAP_IOU) -> Detections:
        """One object reported under two classes, once: of detections overlapping by more
        than ``iou`` (whatever their classes), the higher score stays."""
        return self.nms(iou, class_agnostic=True)

    def describe(self, target: int, **kwargs: Any) -> Any:
        """`refexp.describe` on these detections."""
        from ..describe import describe

        return describe(self.boxes, self.labels, target, image_size=self.image_size, **kwargs)

    def describe_all(self, **kwargs: Any) -> Any:
        """`refexp.describe_all` on these detections."""
        from ..describe import describe_all

        return describe_all(self.boxes, self.labels, image_size=self.image_size, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """A scene file (`refexp.data.scene_file`): ``{"image_size": [w, h], "box_format":
        "xyxy", "objects": [{"label", "box", "_score"}]}`` (the score as ``_score``, a key
        the scene-file reader keeps out of the scene)."""
        return {
            "image_size": list(self.image_size),
            "box_format": "xyxy",
            "objects": [
                {"label": lab, "box": [round(float(v), 2) for v in b], "_score": round(float(s), 4)}
                for lab, b, s in zip(self.labels, self.boxes, self.scores)
            ],
        }


def as_numpy(x: Any) -> np.ndarray:
    if hasattr(x, "detach") and hasattr(x, "cpu"):
        x = x.detach().cpu().numpy()
    return np.asarray(x)


def class_names(ids: np.ndarray, names: Any, what: str) -> list[str]:
    out = []
    for i in ids.astype(int).tolist():
        try:
            out.append(str(names[i]))
        except (KeyError, IndexError, TypeError) as e:
            raise InputError(f"{what}: class id {i} is not in the class names given") from e
    return out
