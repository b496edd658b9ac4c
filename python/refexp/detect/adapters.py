"""Adapters from other detectors' output to `Detections`: torchvision, ultralytics,
supervision, COCO annotations, the TF Object Detection API (the paper authors' format) and ROS
`vision_msgs`. Each imports nothing beyond numpy. Those that carry scores drop detections
below ``score_threshold``, by default `DEFAULT_SCORE_THRESHOLD` (0.3) for all of them."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from .names import coco91_names
from .types import DEFAULT_SCORE_THRESHOLD, Detections, as_numpy, class_names

__all__ = [
    "from_coco",
    "from_supervision",
    "from_tf_object_detection",
    "from_torchvision",
    "from_ultralytics",
    "from_vision_msgs",
]


def from_torchvision(
    output: Mapping[str, Any],
    image_size: tuple[float, float],
    names: Sequence[str] | Mapping[int, str] | None = None,
    score_threshold: float = DEFAULT_SCORE_THRESHOLD,
) -> Detections:
    """One torchvision detection dict (`boxes` xyxy pixels, `labels` ids, `scores`), e.g.
    `model([img])[0]`. `names` maps ids to names; default torchvision's COCO categories."""
    for key in ("boxes", "labels", "scores"):
        if key not in output:
            raise InputError(f"a torchvision detection dict has '{key}'; got {sorted(output)}")
    if names is None:
        names = coco91_names()
    scores = as_numpy(output["scores"]).astype(np.float32).reshape(-1)
    dets = Detections(
        as_numpy(output["boxes"]).reshape(-1, 4),
        class_names(as_numpy(output["labels"]).reshape(-1), names, "torchvision output"),
        scores,
        image_size,
    )
    return dets.above(score_threshold)


def from_ultralytics(result: Any, score_threshold: float = DEFAULT_SCORE_THRESHOLD) -> Detections:
    """One ultralytics `Results` (`result.boxes.xyxy/conf/cls`, `result.names`,
    `result.orig_shape` as (height, width))."""
    try:
        boxes = result.boxes
        xyxy, conf, cls = as_numpy(boxes.xyxy), as_numpy(boxes.conf), as_numpy(boxes.cls)
        h, w = result.orig_shape[:2]
        names = result.names
    except AttributeError as e:
        raise InputError(f"not an ultralytics Results object: {e}") from e
    return Detections(xyxy, class_names(cls, names, "ultralytics"), conf, (w, h)).above(
        score_threshold
    )


def from_supervision(
    detections: Any,
    image_size: tuple[float, float],
    names: Sequence[str] | Mapping[int, str] | None = None,
) -> Detections:
    """A supervision `Detections` (`xyxy`, `confidence`, `class_id`, and class names in
    `data["class_name"]` or from `names`)."""
    try:
        xyxy = as_numpy(detections.xyxy)
        conf = detections.confidence
        data = getattr(detections, "data", {}) or {}
        class_id = detections.class_id
    except AttributeError as e:
        raise InputError(f"not a supervision Detections object: {e}") from e
    if "class_name" in data:
        labels = [str(v) for v in data["class_name"]]
    elif names is not None and class_id is not None:
        labels = class_names(as_numpy(class_id), names, "supervision")
    else:
        raise InputError("supervision Detections without data['class_name']: pass names=...")
    scores = np.ones(len(labels), np.float32) if conf is None else as_numpy(conf)
    return Detections(xyxy, labels, scores, image_size)


def from_coco(annotations: Any, image_id: Any = None) -> Detections:
    """One image's annotations from a COCO file (a path or the decoded dict), read by the one
    COCO reader (the engine's, as ``refexp scenes --from coco``) with its one rule: crowd
    annotations (``iscrowd``) are left out, and a ``category_id`` missing from
    ``categories`` is an error that names it. Boxes ``[x, y, w, h]`` pixels, names from
    ``categories``, size from ``images``, scores from a results file's ``score`` (else 1).
    `image_id` picks the image (default: the only one)."""
    from .. import _refexp

    if isinstance(annotations, (str, os.PathLike)):
        coco = _refexp.Coco(str(annotations))
    else:
        try:
            text = json.dumps(annotations)
        except (TypeError, ValueError) as e:
            raise InputError(f"the COCO document is not JSON data: {e}") from e
        coco = _refexp.Coco.from_text(text)
    if image_id is None:
        if len(coco) != 1:
            raise InputError(f"the file has {len(coco)} images: pass image_id=...")
        k = 0
    else:
        found = coco.find(str(image_id))
        if found is None:
            raise InputError(f"image_id {image_id} is not in the file")
        k = found
    labels, xywh, scores, _ = coco.objects(k)
    boxes = np.array(xywh, dtype=np.float32).reshape(-1, 4)
    boxes[:, 2:] += boxes[:, :2]
    score = np.nan_to_num(np.array(scores, dtype=np.float32), nan=1.0)
    size, _ = coco.image(k)
    return Detections(boxes, labels, score, size)


def from_tf_object_detection(
    output: Mapping[str, Any],
    image_size: tuple[float, float],
    names: Sequence[str] | Mapping[int, str],
    score_threshold: float = DEFAULT_SCORE_THRESHOLD,
) -> Detections:
    """A TF Object Detection API output dict, the paper authors' format: `detection_boxes`
    normalised `[ymin, xmin, ymax, xmax]`, `detection_classes`, `detection_scores`, optional
    `num_detections`."""
    try:
        raw = as_numpy(output["detection_boxes"]).reshape(-1, 4).astype(np.float32)
        classes = as_numpy(output["detection_classes"]).reshape(-1)
        scores = as_numpy(output["detection_scores"]).reshape(-1).astype(np.float32)
    except KeyError as e:
        raise InputError(f"a TF Object Detection output dict has {e}") from e
    if "num_detections" in output:
        k = int(as_numpy(output["num_detections"]).reshape(-1)[0])
        raw, classes, scores = raw[:k], classes[:k], scores[:k]
    w, h = image_size
    boxes = raw[:, [1, 0, 3, 2]] * np.array([w, h, w, h], np.float32)
    return Detections(boxes, class_names(classes, names, "TF detection"), scores, image_size).above(
        score_threshold
    )


def from_vision_msgs(detections: Any, image_size: tuple[float, float]) -> Detections:
    """ROS 2 `vision_msgs/Detection2DArray`-style input, as a message or dicts: each detection
    has `bbox.center.position.{x,y}` (or `bbox.center.{x,y}`), `bbox.size_x/size_y` in pixels
    and `results[0].hypothesis.{class_id, score}`."""
    items = (
        detections.get("detections", detections)
        if isinstance(detections, Mapping)
        else (getattr(detections, "detections", detections))
    )

    def get(obj: Any, *path: str) -> Any:
        for p in path:
            obj = obj[p] if isinstance(obj, Mapping) else getattr(obj, p)
        return obj

    boxes, labels, scores = [], [], []
    for k, d in enumerate(items):
        try:
            centre = get(d, "bbox", "center")
            try:
                cx, cy = get(centre, "position", "x"), get(centre, "position", "y")
            except (KeyError, AttributeError):
                cx, cy = get(centre, "x"), get(centre, "y")
            sx, sy = get(d, "bbox", "size_x"), get(d, "bbox", "size_y")
            hyp = get(d, "results")[0]
            try:
                hyp = get(hyp, "hypothesis")
            except (KeyError, AttributeError):
                pass
            labels.append(str(get(hyp, "class_id")))
            scores.append(float(get(hyp, "score")))
        except (KeyError, AttributeError, IndexError, TypeError) as e:
            raise InputError(f"detections[{k}] is not a vision_msgs Detection2D: {e}") from e
        boxes.append([cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2])
    return Detections(np.array(boxes, np.float32), labels, np.array(scores), image_size)
