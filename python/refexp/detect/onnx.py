"""`OnnxDetector`: any COCO-style ONNX detector, run with onnxruntime on the CPU, offline."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DetectorError, MissingExtraError, ModelError, ModelNotFoundError
from .image import load_image
from .types import DEFAULT_SCORE_THRESHOLD, Detections

__all__ = ["OnnxDetector"]


class OnnxDetector:
    """An ONNX detector run with onnxruntime on the CPU (see the module docs for the layout).

    Args:
        path: the .onnx file.
        score_threshold: drop detections below it.
        classes: class names by index; default the model's `classes` metadata (a JSON list).
        nms_iou: per-class non-maximum suppression threshold (None: off). Small single-stage
            detectors can give one object two rows; a duplicate makes a scene look ambiguous.
        threads: onnxruntime intra-op threads (1 leaves the other cores to the robot).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        score_threshold: float = DEFAULT_SCORE_THRESHOLD,
        classes: Sequence[str] | None = None,
        nms_iou: float | None = 0.5,
        threads: int = 1,
    ) -> None:
        try:
            import onnxruntime as ort
        except ImportError as e:
            raise MissingExtraError("OnnxDetector (onnxruntime)", "detect") from e
        p = Path(path)
        if not p.is_file():
            raise ModelNotFoundError(f"ONNX detector {str(p)!r} does not exist")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        try:
            self.session = ort.InferenceSession(str(p), opts, providers=["CPUExecutionProvider"])
        except Exception as e:  # onnxruntime raises its own exception types
            raise ModelError(f"cannot load ONNX detector {str(p)!r}: {e}") from e
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if len(inputs) != 1 or len(outputs) < 1:
            raise ModelError("an ONNX detector needs exactly one input (the image)")
        self.input_name, self.output_name = inputs[0].name, outputs[0].name
        shape = inputs[0].shape
        if len(shape) != 4 or not all(isinstance(s, int) for s in shape[1:]):
            raise ModelError(f"the ONNX input must be a fixed-size image batch, got {shape}")
        self.channels_last = shape[3] == 3
        self.height, self.width = (shape[1], shape[2]) if self.channels_last else shape[2:]
        meta = self.session.get_modelmeta().custom_metadata_map
        if classes is None and "classes" in meta:
            try:
                classes = [str(c) for c in json.loads(meta["classes"])]
            except (ValueError, TypeError) as e:
                raise ModelError(f"the ONNX 'classes' metadata is not a JSON list: {e}") from e
        if classes is None:
            raise ModelError("the ONNX model has no 'classes' metadata: pass classes=[...]")
        self.classes = list(classes)
        self.score_threshold = score_threshold
        self.nms_iou = nms_iou
        self.path = p

    def __call__(self, image: Any) -> Detections:
        from PIL import Image

        im = load_image(image)
        w, h = im.size
        x = np.asarray(
            im.resize((self.width, self.height), Image.Resampling.BICUBIC), dtype=np.float32
        )[None]
        if not self.channels_last:
            x = x.transpose(0, 3, 1, 2)
        out = np.asarray(self.session.run([self.output_name], {self.input_name: x})[0])
        if out.ndim != 3 or out.shape[-1] != 6:
            raise DetectorError(f"expected detections of shape [1, K, 6], got {list(out.shape)}")
        rows = out[0]
        rows = rows[rows[:, 4] >= self.score_threshold]
        cls = rows[:, 5].astype(int)
        if len(cls) and (cls.min() < 0 or cls.max() >= len(self.classes)):
            raise DetectorError(
                f"class index {int(cls.max())} beyond the {len(self.classes)} names"
            )
        scale = np.array([w / self.width, h / self.height] * 2, np.float32)
        boxes = np.clip(rows[:, :4] * scale, 0, [w, h, w, h])
        dets = Detections(boxes, [self.classes[c] for c in cls], rows[:, 4], (w, h))
        return dets.nms(self.nms_iou) if self.nms_iou is not None else dets
