"""ROS 2 messages to refexp's inputs, without importing ROS: works on rclpy messages and on
`rosbags` messages alike (both have the vision_msgs / sensor_msgs field names).

* `frame_of`: a `vision_msgs/Detection2DArray` as boxes (xyxy pixels), labels, detection ids
  and scores; detections that cannot be used are dropped, each with the kind of problem;
* `depth_of`: each box's median depth in metres from a `sensor_msgs/Image` (16UC1
  millimetres or 32FC1 metres), ignoring missing and bad pixels;
* `read_labels`: a label file (one class name per line, line k naming class id k; or a JSON
  object from class id to name);
* `detection_array`: boxes, classes and ids as a Detection2DArray (this one needs
  vision_msgs), for publishing detections to the node.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["Frame", "depth_of", "detection_array", "frame_of", "read_labels", "stamp_of"]


@dataclass
class Frame:
    """The usable detections of one message, in its order."""

    boxes: list[list[float]] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)
    ids: list[str] = field(default_factory=list)
    scores: list[float] = field(default_factory=list)
    #: Indices into the message's detections, one per kept detection.
    source: list[int] = field(default_factory=list)
    #: (kind, detail) of every dropped detection.
    dropped: list[tuple[str, str]] = field(default_factory=list)


def read_labels(path: str | Path) -> dict[str, str]:
    """Class id -> name from a label file: a JSON object, or one name per line (line k is
    class id k, counted from 0; blank lines keep their number)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"cannot read the label file {p}: {e}") from e
    if text.lstrip().startswith("{"):
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise InputError(f"label file {p}: not valid JSON: {e}") from e
        if not isinstance(doc, dict):
            raise InputError(f"label file {p}: expected an object from class id to name")
        return {str(k): str(v) for k, v in doc.items()}
    return {str(k): line.strip() for k, line in enumerate(text.splitlines()) if line.strip()}


def stamp_of(header: Any) -> float:
    """A header's stamp in seconds."""
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def frame_of(msg: Any, labels: Mapping[str, str] | None = None, min_score: float = 0.0) -> Frame:
    """The usable detections of a Detection2DArray: the class is the first hypothesis'
    ``class_id`` (through ``labels`` when given), the box the bbox's centre and size in
    pixels, the id the detection's ``id``. Dropped: no hypothesis, a class the label map does
    not know, a score below ``min_score``, a box that is not finite or has no size."""
    out = Frame()
    for k, d in enumerate(msg.detections):
        if not d.results:
            out.dropped.append(("no hypothesis", f"detection {k}"))
            continue
        hyp = d.results[0].hypothesis
        class_id, score = str(hyp.class_id), float(hyp.score)
        if labels is not None and class_id not in labels:
            out.dropped.append(("unknown class id", class_id))
            continue
        if score < min_score:
            continue
        c, sx, sy = d.bbox.center.position, float(d.bbox.size_x), float(d.bbox.size_y)
        cx, cy = float(c.x), float(c.y)
        if not all(math.isfinite(v) for v in (cx, cy, sx, sy)) or sx <= 0 or sy <= 0:
            out.dropped.append(("bad box", f"detection {k}: centre {cx}, {cy}, size {sx} x {sy}"))
            continue
        out.boxes.append([cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2])
        # The same class id as the same `str` object every frame (interned): refexp then
        # reads each label once, not once per message.
        out.labels.append(labels[class_id] if labels is not None else sys.intern(class_id))
        out.ids.append(str(d.id))
        out.scores.append(score)
        out.source.append(k)
    return out


def depth_of(image: Any, boxes: list[list[float]], image_size: tuple[float, float]) -> list[float]:
    """The median depth (metres) of the valid pixels inside each xyxy box.

    Raises:
        InputError: an encoding other than 16UC1 (or mono16) and 32FC1, an image whose size
            is not the detections' image size, or a box with no valid depth pixel (zero,
            NaN or infinite ones are not valid).
    """
    h, w, step = int(image.height), int(image.width), int(image.step)
    if (w, h) != (round(image_size[0]), round(image_size[1])):
        raise InputError(
            f"the depth image is {w} x {h} but the detections' image is "
            f"{image_size[0]:g} x {image_size[1]:g}"
        )
    order = ">" if image.is_bigendian else "<"
    enc = str(image.encoding)
    raw = np.frombuffer(bytes(image.data), dtype=np.uint8)
    if enc in ("16UC1", "mono16"):
        a = raw[: h * step].view(order + "u2").reshape(h, step // 2)[:, :w]
        metres = a.astype(np.float32) / 1000.0
    elif enc == "32FC1":
        a = raw[: h * step].view(order + "f4").reshape(h, step // 4)[:, :w]
        metres = a.astype(np.float32)
    else:
        raise InputError(f"depth encoding {enc!r} is not 16UC1 (mm) or 32FC1 (m)")
    out = []
    for k, (x0, y0, x1, y1) in enumerate(boxes):
        c0, r0 = max(math.floor(x0), 0), max(math.floor(y0), 0)
        c1, r1 = min(math.ceil(x1), w), min(math.ceil(y1), h)
        patch = metres[r0:r1, c0:c1]
        good = patch[np.isfinite(patch) & (patch > 0)]
        if good.size == 0:
            raise InputError(f"no valid depth inside box {k}")
        out.append(float(np.median(good)))
    return out


def detection_array(
    boxes: Any, class_ids: Sequence[str], ids: Sequence[str], score: float = 1.0
) -> Any:
    """A ``vision_msgs/Detection2DArray`` (an rclpy message; needs vision_msgs) of xyxy pixel
    boxes, one hypothesis (``class_id``, ``score``) per detection and its ``id``; the header
    is left for the caller to stamp."""
    from vision_msgs.msg import (
        BoundingBox2D,
        Detection2D,
        Detection2DArray,
        ObjectHypothesis,
        ObjectHypothesisWithPose,
        Point2D,
        Pose2D,
    )

    msg = Detection2DArray()
    for b, class_id, det_id in zip(boxes, class_ids, ids):
        x0, y0, x1, y1 = (float(v) for v in b)
        d = Detection2D(id=str(det_id))
        d.results = [
            ObjectHypothesisWithPose(hypothesis=ObjectHypothesis(class_id=class_id, score=score))
        ]
        centre = Pose2D(position=Point2D(x=(x0 + x1) / 2, y=(y0 + y1) / 2))
        d.bbox = BoundingBox2D(center=centre, size_x=x1 - x0, size_y=y1 - y0)
        msg.detections.append(d)
    return msg
