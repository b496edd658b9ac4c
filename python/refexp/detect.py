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

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._convert import ious
from .errors import DetectorError, InputError, ModelError, ModelNotFoundError

__all__ = [
    "DEFAULT_SCORE_THRESHOLD",
    "Detections",
    "DetectorError",
    "OnnxDetector",
    "TorchvisionDetector",
    "detect",
    "from_coco",
    "from_supervision",
    "from_tf_object_detection",
    "from_torchvision",
    "from_ultralytics",
    "from_vision_msgs",
    "load_image",
]

#: Detections below this score are dropped (the authors' code used 0.3).
DEFAULT_SCORE_THRESHOLD = 0.3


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

    def describe(self, target: int, **kwargs: Any) -> Any:
        """`refexp.describe` on these detections."""
        from .api import describe

        return describe(self.boxes, self.labels, target, image_size=self.image_size, **kwargs)

    def describe_all(self, **kwargs: Any) -> Any:
        """`refexp.describe_all` on these detections."""
        from .api import describe_all

        return describe_all(self.boxes, self.labels, image_size=self.image_size, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: `{"image_size": [w, h], "objects": [{"label", "box", "score"}]}`."""
        return {
            "image_size": list(self.image_size),
            "box_format": "xyxy",
            "objects": [
                {"label": lab, "box": [round(float(v), 2) for v in b], "score": round(float(s), 4)}
                for lab, b, s in zip(self.labels, self.boxes, self.scores)
            ],
        }


# ---- adapters ---------------------------------------------------------------------------


def _numpy(x: Any) -> np.ndarray:
    if hasattr(x, "detach") and hasattr(x, "cpu"):
        x = x.detach().cpu().numpy()
    return np.asarray(x)


def _names(ids: np.ndarray, names: Any, what: str) -> list[str]:
    out = []
    for i in ids.astype(int).tolist():
        try:
            out.append(str(names[i]))
        except (KeyError, IndexError, TypeError) as e:
            raise InputError(f"{what}: class id {i} is not in the class names given") from e
    return out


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
    scores = _numpy(output["scores"]).astype(np.float32).reshape(-1)
    dets = Detections(
        _numpy(output["boxes"]).reshape(-1, 4),
        _names(_numpy(output["labels"]).reshape(-1), names, "torchvision output"),
        scores,
        image_size,
    )
    return dets.above(score_threshold)


def from_ultralytics(result: Any, score_threshold: float = 0.0) -> Detections:
    """One ultralytics `Results` (`result.boxes.xyxy/conf/cls`, `result.names`,
    `result.orig_shape` as (height, width))."""
    try:
        boxes = result.boxes
        xyxy, conf, cls = _numpy(boxes.xyxy), _numpy(boxes.conf), _numpy(boxes.cls)
        h, w = result.orig_shape[:2]
        names = result.names
    except AttributeError as e:
        raise InputError(f"not an ultralytics Results object: {e}") from e
    return Detections(xyxy, _names(cls, names, "ultralytics"), conf, (w, h)).above(score_threshold)


def from_supervision(
    detections: Any,
    image_size: tuple[float, float],
    names: Sequence[str] | Mapping[int, str] | None = None,
) -> Detections:
    """A supervision `Detections` (`xyxy`, `confidence`, `class_id`, and class names in
    `data["class_name"]` or from `names`)."""
    try:
        xyxy = _numpy(detections.xyxy)
        conf = detections.confidence
        data = getattr(detections, "data", {}) or {}
        class_id = detections.class_id
    except AttributeError as e:
        raise InputError(f"not a supervision Detections object: {e}") from e
    if "class_name" in data:
        labels = [str(v) for v in data["class_name"]]
    elif names is not None and class_id is not None:
        labels = _names(_numpy(class_id), names, "supervision")
    else:
        raise InputError("supervision Detections without data['class_name']: pass names=...")
    scores = np.ones(len(labels), np.float32) if conf is None else _numpy(conf)
    return Detections(xyxy, labels, scores, image_size)


def from_coco(annotations: Any, image_id: int | None = None) -> Detections:
    """One image's annotations from a COCO file (a path or the decoded dict): boxes
    `[x, y, w, h]` pixels, names from `categories`, size from `images`. `image_id` picks the
    image (default: the only one)."""
    doc = annotations
    if isinstance(annotations, (str, os.PathLike)):
        try:
            doc = json.loads(Path(annotations).read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise InputError(f"cannot read COCO file {str(annotations)!r}: {e}") from e
    try:
        images = {im["id"]: im for im in doc["images"]}
        cats = {c["id"]: c["name"] for c in doc["categories"]}
        anns = doc["annotations"]
    except (KeyError, TypeError) as e:
        raise InputError(
            f"not a COCO annotation file (images, categories, annotations): {e}"
        ) from e
    if image_id is None:
        if len(images) != 1:
            raise InputError(f"the file has {len(images)} images: pass image_id=...")
        image_id = next(iter(images))
    if image_id not in images:
        raise InputError(f"image_id {image_id} is not in the file")
    mine = [a for a in anns if a.get("image_id") == image_id]
    boxes = np.array([a["bbox"] for a in mine], dtype=np.float32).reshape(-1, 4)
    boxes[:, 2:] += boxes[:, :2]
    labels = _names(np.array([a["category_id"] for a in mine]), cats, "COCO")
    scores = np.array([a.get("score", 1.0) for a in mine], dtype=np.float32)
    im = images[image_id]
    return Detections(boxes, labels, scores, (im["width"], im["height"]))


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
        raw = _numpy(output["detection_boxes"]).reshape(-1, 4).astype(np.float32)
        classes = _numpy(output["detection_classes"]).reshape(-1)
        scores = _numpy(output["detection_scores"]).reshape(-1).astype(np.float32)
    except KeyError as e:
        raise InputError(f"a TF Object Detection output dict has {e}") from e
    if "num_detections" in output:
        k = int(_numpy(output["num_detections"]).reshape(-1)[0])
        raw, classes, scores = raw[:k], classes[:k], scores[:k]
    w, h = image_size
    boxes = raw[:, [1, 0, 3, 2]] * np.array([w, h, w, h], np.float32)
    return Detections(boxes, _names(classes, names, "TF detection"), scores, image_size).above(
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


# ---- images and detectors ---------------------------------------------------------------


def load_image(image: Any) -> Any:
    """A Pillow RGB image from a path, a Pillow image or an (H, W, 3) uint8 array."""
    try:
        from PIL import Image
    except ImportError as e:
        raise DetectorError("reading images needs Pillow: pip install 'refexp[detect]'") from e
    if isinstance(image, (str, os.PathLike)):
        p = Path(image)
        if not p.is_file():
            raise InputError(f"image file {str(p)!r} does not exist")
        try:
            with Image.open(p) as im:
                return im.convert("RGB")
        except OSError as e:
            raise InputError(f"cannot read image {str(p)!r}: {e}") from e
    if isinstance(image, np.ndarray):
        if image.ndim != 3 or image.shape[2] not in (3, 4):
            raise InputError(f"an image array must be (H, W, 3), got shape {image.shape}")
        return Image.fromarray(np.ascontiguousarray(image[:, :, :3]).astype(np.uint8))
    if hasattr(image, "convert"):
        return image.convert("RGB")
    raise InputError("image must be a path, a Pillow image or an (H, W, 3) array")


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
            raise DetectorError(
                "OnnxDetector needs onnxruntime: pip install 'refexp[detect]'"
            ) from e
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


class TorchvisionDetector:
    """Mask R-CNN ResNet-50-FPN v2 (COCO), the paper's detector family.

    Args:
        weights: "DEFAULT" (torchvision's COCO weights, downloaded once), a path to a saved
            state dict, or None (random weights: plumbing tests only).
        score_threshold: drop detections below it (the authors used 0.3).
        device: a torch device.
    """

    def __init__(
        self,
        weights: str | os.PathLike[str] | None = "DEFAULT",
        score_threshold: float = DEFAULT_SCORE_THRESHOLD,
        device: str = "cpu",
    ) -> None:
        try:
            import torch
            from torchvision.models.detection import (
                MaskRCNN_ResNet50_FPN_V2_Weights,
                maskrcnn_resnet50_fpn_v2,
            )
        except ImportError as e:
            raise DetectorError(
                "TorchvisionDetector needs torch and torchvision: pip install 'refexp[torchvision]'"
            ) from e
        self.torch = torch
        if weights == "DEFAULT":
            net = maskrcnn_resnet50_fpn_v2(weights=MaskRCNN_ResNet50_FPN_V2_Weights.DEFAULT)
        else:
            net = maskrcnn_resnet50_fpn_v2(weights=None, weights_backbone=None, num_classes=91)
            if weights is not None:
                p = Path(weights)
                if not p.is_file():
                    raise ModelNotFoundError(f"weights file {str(p)!r} does not exist")
                try:
                    net.load_state_dict(torch.load(p, map_location="cpu", weights_only=True))
                except Exception as e:  # torch raises RuntimeError, pickle errors, ...
                    raise ModelError(f"cannot load Mask R-CNN weights {str(p)!r}: {e}") from e
        self.net = net.eval().to(device)
        self.device = device
        self.score_threshold = score_threshold
        self.names = coco91_names()

    def __call__(self, image: Any) -> Detections:
        im = load_image(image)
        x = self.torch.from_numpy(np.asarray(im, dtype=np.float32) / 255.0).permute(2, 0, 1)
        with self.torch.inference_mode():
            out = self.net([x.to(self.device)])[0]
        return from_torchvision(out, im.size, self.names, self.score_threshold)


def coco91_names() -> list[str]:
    """torchvision's COCO category list (91 ids, 'N/A' in the gaps, '__background__' at 0)."""
    return list(_COCO91)


_COCO91_WORDS = (
    "__background__ person bicycle car motorcycle airplane bus train truck boat "
    "traffic_light fire_hydrant N/A stop_sign parking_meter bench bird cat dog horse sheep "
    "cow elephant bear zebra giraffe N/A backpack umbrella N/A N/A handbag tie suitcase "
    "frisbee skis snowboard sports_ball kite baseball_bat baseball_glove skateboard "
    "surfboard tennis_racket bottle N/A wine_glass cup fork knife spoon bowl banana apple "
    "sandwich orange broccoli carrot hot_dog pizza donut cake chair couch potted_plant bed "
    "N/A dining_table N/A N/A toilet N/A tv laptop mouse remote keyboard cell_phone "
    "microwave oven toaster sink refrigerator N/A book clock vase scissors teddy_bear "
    "hair_drier toothbrush"
)
_COCO91 = tuple(w.replace("_", " ") if w != "__background__" else w for w in _COCO91_WORDS.split())


def detect(image: Any, detector: Any = None, score_threshold: float | None = None) -> Detections:
    """Detects objects in `image` (a path, Pillow image or array).

    `detector` is a callable (an `OnnxDetector` or `TorchvisionDetector`), a path to an .onnx
    file, or "maskrcnn" (torchvision's Mask R-CNN). None uses the environment variable
    `REFEXP_DETECTOR` (same values)."""
    det = detector if detector is not None else os.environ.get("REFEXP_DETECTOR")
    if det is None:
        raise InputError(
            "no detector: pass detector=PATH.onnx or 'maskrcnn', or set REFEXP_DETECTOR"
        )
    if isinstance(det, (str, os.PathLike)):
        th = DEFAULT_SCORE_THRESHOLD if score_threshold is None else score_threshold
        if str(det) == "maskrcnn":
            det = TorchvisionDetector(score_threshold=th)
        else:
            det = OnnxDetector(det, score_threshold=th)
    result = det(image)
    if not isinstance(result, Detections):
        raise DetectorError("the detector must return refexp.detect.Detections")
    return result
