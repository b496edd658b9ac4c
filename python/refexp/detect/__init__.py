"""From an image, or from another detector's output, to the boxes and labels refexp describes.

`Detections` is the one data type: boxes in xyxy pixels, scores, class names and the image
size. `refexp.describe(dets, t)` and `dets.describe(t)` accept it directly. Two detectors
produce it, each an optional extra:

* `OnnxDetector(path)`: onnxruntime on the CPU, offline (`pip install 'refexp[detect]'`). It
  reads any ONNX detector with one image input (NHWC or NCHW, float32 0-255, fixed size) and one
  output of `[1, K, 6]` rows `x1, y1, x2, y2, score, class` in input pixels. The class names
  come from the model's `classes` metadata, or from `classes=`.
* `TorchvisionDetector()`: Mask R-CNN ResNet-50-FPN v2 trained on COCO, the paper's detector
  family (`pip install 'refexp[torchvision]'`). Weights come from torchvision's own mechanism
  (downloaded once, on a connected machine) or from a local file (`weights="model.pth"`).

Adapters from other detectors' output: `from_torchvision`, `from_ultralytics`,
`from_supervision`, `from_coco`, `from_tf_object_detection` (the paper authors' format) and
`from_vision_msgs`. Each imports nothing beyond numpy.

No third-party weights are bundled: the caller passes a path, or torchvision fetches its own.
"""

from __future__ import annotations

from ..errors import DetectorError
from .adapters import (
    from_coco,
    from_supervision,
    from_tf_object_detection,
    from_torchvision,
    from_ultralytics,
    from_vision_msgs,
)
from .image import load_image
from .names import coco91_names
from .onnx import OnnxDetector
from .run import detect
from .torchvision import TorchvisionDetector
from .types import DEFAULT_SCORE_THRESHOLD, OVERLAP_IOU, Detections

__all__ = [
    "DEFAULT_SCORE_THRESHOLD",
    "OVERLAP_IOU",
    "Detections",
    "DetectorError",
    "OnnxDetector",
    "TorchvisionDetector",
    "coco91_names",
    "detect",
    "from_coco",
    "from_supervision",
    "from_tf_object_detection",
    "from_torchvision",
    "from_ultralytics",
    "from_vision_msgs",
    "load_image",
]
