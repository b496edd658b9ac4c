"""Detections, adapters, target selection, the detectors, drawing and the image CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import refexp
from refexp import InputError
from refexp.cli.targets import select_target
from refexp.detect import (
    Detections,
    from_coco,
    from_supervision,
    from_tf_object_detection,
    from_torchvision,
    from_ultralytics,
    from_vision_msgs,
)

from conftest import need_module, need_shared

ROOT = Path(__file__).resolve().parents[1]
BOXES = np.array([[10, 10, 50, 50], [60, 10, 100, 50], [0, 0, 200, 100]], np.float32)
LABELS = ["cup", "cup", "table"]


def onnx_model() -> Path:
    return need_shared("models", "centernet-mobilenetv3-coco80.onnx")


def photo(name: str = "ambiguous_scene.jpg") -> Path:
    return need_shared("data", "images", name)


# ---- the data type and the adapters -------------------------------------------------------


def test_detections_validate_and_convert() -> None:
    d = Detections(BOXES, LABELS, [0.9, 0.5, 0.2], (200, 100))
    assert len(d) == 3 and d.boxes.dtype == np.float32
    assert d.above(0.4).labels == ["cup", "cup"]
    assert Detections(BOXES, LABELS, image_size=(200, 100)).scores.tolist() == [1, 1, 1]
    with pytest.raises(InputError, match="as many boxes, labels and scores"):
        Detections(BOXES, ["cup"], image_size=(200, 100))
    with pytest.raises(InputError, match="image_size"):
        Detections(BOXES, LABELS, image_size=(0, 100))
    with pytest.raises(InputError, match=r"shape \(N, 4\)"):
        Detections([[1, 2, 3]], ["cup"], image_size=(9, 9))
    assert len(d.select([])) == 0 and d.select([2, 0]).labels == ["table", "cup"]
    doc = d.to_dict()
    assert doc["box_format"] == "xyxy" and doc["objects"][2]["label"] == "table"


def test_nms_drops_same_class_duplicates_only() -> None:
    boxes = [[0, 0, 10, 10], [1, 0, 11, 10], [0, 0, 10, 10], [50, 50, 60, 60]]
    d = Detections(boxes, ["bottle", "bottle", "cup", "bottle"], [0.35, 0.31, 0.3, 0.9], (99, 99))
    assert d.nms(0.5).labels == ["bottle", "bottle", "cup"]
    assert d.nms(0.5).scores.tolist() == pytest.approx([0.9, 0.35, 0.3])
    assert len(d.nms(0.5, class_agnostic=True)) == 2


def test_describe_accepts_detections() -> None:
    d = Detections(BOXES, LABELS, image_size=(200, 100))
    e = refexp.describe(d, 1)
    assert e == refexp.describe(BOXES, LABELS, 1, image_size=(200, 100))
    assert d.describe(1) == e and refexp.describe(d, t=1) == e
    assert len(refexp.describe_all(d)) == 3
    with pytest.raises(InputError, match="labels come from them"):
        refexp.describe(d, LABELS, 1)


def test_from_torchvision_dict() -> None:
    out = {
        "boxes": BOXES,
        "labels": np.array([47, 47, 67]),
        "scores": np.array([0.9, 0.8, 0.1]),
    }
    d = from_torchvision(out, (200, 100))
    assert d.labels == ["cup", "cup"]  # the table scored below 0.3
    assert from_torchvision(out, (200, 100), score_threshold=0).labels[2] == "dining table"
    with pytest.raises(InputError, match="'boxes'"):
        from_torchvision({"labels": [], "scores": []}, (1, 1))


def test_from_ultralytics_results_shape() -> None:
    result = SimpleNamespace(
        boxes=SimpleNamespace(xyxy=BOXES, conf=np.array([0.9, 0.8, 0.7]), cls=np.array([0, 0, 1])),
        names={0: "cup", 1: "dining table"},
        orig_shape=(100, 200),
    )
    d = from_ultralytics(result)
    assert d.labels == ["cup", "cup", "dining table"] and d.image_size == (200.0, 100.0)
    with pytest.raises(InputError, match="ultralytics"):
        from_ultralytics(object())


def test_from_ultralytics_real_results() -> None:
    need_module("ultralytics")
    import torch
    from ultralytics.engine.results import Results

    rows = torch.tensor(
        [[10, 10, 50, 50, 0.9, 0], [60, 10, 100, 50, 0.8, 0], [0, 0, 200, 100, 0.7, 1]]
    )
    r = Results(
        np.zeros((100, 200, 3), np.uint8), path="x.jpg", names={0: "cup", 1: "table"}, boxes=rows
    )
    d = from_ultralytics(r)
    assert d.labels == LABELS and d.image_size == (200.0, 100.0)
    assert np.allclose(d.boxes, BOXES) and np.allclose(d.scores, [0.9, 0.8, 0.7])


def test_from_supervision_real_detections() -> None:
    need_module("supervision")
    import supervision as sv

    det = sv.Detections(
        xyxy=BOXES.astype(np.float64),
        confidence=np.array([0.9, 0.8, 0.7]),
        class_id=np.array([0, 0, 1]),
        data={"class_name": np.array(LABELS)},
    )
    d = from_supervision(det, (200, 100))
    assert d.labels == LABELS and np.allclose(d.boxes, BOXES)
    plain = sv.Detections(xyxy=BOXES.astype(np.float64), class_id=np.array([0, 0, 1]))
    assert from_supervision(plain, (200, 100), names=["cup", "table"]).scores.tolist() == [1, 1, 1]


def test_from_supervision_detections_shape() -> None:
    det = SimpleNamespace(
        xyxy=BOXES, confidence=np.array([0.9, 0.8, 0.7]), class_id=np.array([0, 0, 1]), data={}
    )
    assert from_supervision(det, (200, 100), names=["cup", "table"]).labels == LABELS
    det.data = {"class_name": np.array(LABELS)}
    assert from_supervision(det, (200, 100)).labels == LABELS
    det.data = {}
    with pytest.raises(InputError, match="names="):
        from_supervision(det, (200, 100))


def test_from_coco_file(tmp_path: Path) -> None:
    doc = {
        "images": [{"id": 7, "width": 200, "height": 100}, {"id": 8, "width": 5, "height": 5}],
        "categories": [{"id": 47, "name": "cup"}, {"id": 67, "name": "dining table"}],
        "annotations": [
            {"image_id": 7, "bbox": [10, 10, 40, 40], "category_id": 47},
            {"image_id": 8, "bbox": [0, 0, 1, 1], "category_id": 47},
            {"image_id": 7, "bbox": [0, 0, 200, 100], "category_id": 67},
        ],
    }
    path = tmp_path / "coco.json"
    path.write_text(json.dumps(doc))
    d = from_coco(path, image_id=7)
    assert d.labels == ["cup", "dining table"]
    assert d.boxes.tolist() == [[10, 10, 50, 50], [0, 0, 200, 100]]
    with pytest.raises(InputError, match="2 images"):
        from_coco(doc)
    with pytest.raises(InputError, match="image_id 9"):
        from_coco(doc, image_id=9)


def test_from_tf_object_detection_authors_format() -> None:
    out = {
        "detection_boxes": np.array([[[0.1, 0.05, 0.5, 0.25], [0.1, 0.3, 0.5, 0.5], [0, 0, 1, 1]]]),
        "detection_classes": np.array([[1, 1, 2]]),
        "detection_scores": np.array([[0.9, 0.8, 0.7]]),
        "num_detections": np.array([2]),
    }
    d = from_tf_object_detection(out, (200, 100), names={1: "cup", 2: "table"})
    assert d.labels == ["cup", "cup"]
    assert np.allclose(d.boxes, [[10, 10, 50, 50], [60, 10, 100, 50]], atol=1e-4)


def test_from_vision_msgs_dicts_and_objects() -> None:
    det = {
        "bbox": {"center": {"position": {"x": 30, "y": 30}}, "size_x": 40, "size_y": 40},
        "results": [{"hypothesis": {"class_id": "cup", "score": 0.9}}],
    }
    d = from_vision_msgs({"detections": [det]}, (200, 100))
    assert d.boxes.tolist() == [[10, 10, 50, 50]] and d.labels == ["cup"]
    msg = SimpleNamespace(
        detections=[
            SimpleNamespace(
                bbox=SimpleNamespace(center=SimpleNamespace(x=80, y=30), size_x=40, size_y=40),
                results=[SimpleNamespace(class_id="cup", score=0.5)],
            )
        ]
    )
    assert from_vision_msgs(msg, (200, 100)).boxes.tolist() == [[60, 10, 100, 50]]
    with pytest.raises(InputError, match=r"detections\[0\]"):
        from_vision_msgs([{"bbox": {}}], (1, 1))


# ---- target selection ---------------------------------------------------------------------


def test_select_target_by_each_rule() -> None:
    assert select_target(BOXES, LABELS, index=2) == 2
    assert select_target(BOXES, LABELS, label="table") == 2
    with pytest.raises(InputError, match=r"2 objects are labelled 'cup'.*0: .*1: "):
        select_target(BOXES, LABELS, label="cup")
    with pytest.raises(InputError, match=r"no object is labelled 'plate'.*cup, table"):
        select_target(BOXES, LABELS, label="plate")
    # a point inside cup 1 and the table: the smaller box wins
    assert select_target(BOXES, LABELS, point=(70, 20)) == 1
    assert select_target(BOXES, LABELS, label="cup", point=(20, 20)) == 0
    assert select_target(BOXES, LABELS, point=(150, 90)) == 2
    with pytest.raises(InputError, match="contains point"):
        select_target(BOXES, LABELS, label="cup", point=(150, 90))
    assert select_target(BOXES, LABELS, box=(58, 12, 98, 52)) == 1
    with pytest.raises(InputError, match="out of range"):
        select_target(BOXES, LABELS, index=3)
    with pytest.raises(InputError, match="give one of"):
        select_target(BOXES, LABELS)


# ---- detectors, pictures, CLI -------------------------------------------------------------


def test_onnx_detector_on_the_real_photos() -> None:
    need_module("onnxruntime")
    need_module("PIL")
    from refexp.detect import OnnxDetector

    det = OnnxDetector(onnx_model())
    d = det(photo())
    # The reference detections of models/README.md (score >= 0.3, BICUBIC), the duplicate
    # bottle row removed by per-class NMS.
    assert d.image_size == (640.0, 576.0)
    assert d.labels == ["cup", "banana", "banana", "apple", "bottle", "scissors"]
    assert d.scores.tolist() == pytest.approx([0.643, 0.614, 0.504, 0.440, 0.351, 0.334], abs=2e-3)
    assert np.allclose(d.boxes[0], [437, 110, 527, 205], atol=1.5)
    assert np.allclose(d.boxes[2], [500, 272, 592, 430], atol=1.5)
    assert len(OnnxDetector(onnx_model(), nms_iou=None)(photo())) == 7
    many = det(photo("tabletop_many.jpg"))
    assert many.labels.count("bottle") == 2 and "knife" in many.labels


def test_torchvision_detector_plumbing_with_random_weights() -> None:
    need_module("torchvision")
    need_module("PIL")
    import torch

    from refexp.detect import TorchvisionDetector

    torch.manual_seed(0)
    det = TorchvisionDetector(weights=None, score_threshold=0.0)
    image = (np.random.default_rng(0).random((120, 160, 3)) * 255).astype(np.uint8)
    d = det(image)
    assert d.image_size == (160.0, 120.0)
    assert d.boxes.shape == (len(d), 4) and len(d.scores) == len(d)
    assert all(lab in refexp.detect.coco91_names() for lab in d.labels)
    assert np.all(d.boxes[:, 2:] <= [160.5, 120.5])


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "refexp", *args], capture_output=True, text=True, timeout=300
    )


def test_photo_to_sentence_and_picture(tmp_path: Path) -> None:
    need_module("onnxruntime")
    need_module("PIL")
    from PIL import Image

    out = tmp_path / "out.png"
    common = [str(photo()), "--detector", str(onnx_model())]
    r = run_cli("describe", *common, "--label", "banana", "--point", "540,350")
    assert r.returncode == 0, r.stderr
    said = r.stdout.strip()
    assert said == "the right banana"  # as the README promises
    r = run_cli("draw", *common, "--label", "banana", "--point", "540,350", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == said
    im = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert im.shape[1] == 640 and im.shape[0] > 576  # the photo plus a caption strip
    d = refexp.detect.detect(photo(), str(onnx_model()))
    e = refexp.describe(d, 2)
    assert e.form == "position"
    # The target's outline (green) and the other banana's, the one the position is counted
    # against (blue), are drawn on their boxes.
    (peer,) = [i for i, v in enumerate(d.labels) if v == "banana" and i != e.target]
    for idx, colour in ((e.target, (0, 200, 0)), (peer, (30, 120, 255))):
        x0, y0, _, y1 = (int(v) for v in d.boxes[idx])
        edge = im[y0 + 1 : y1 - 1, x0 + 1]
        assert np.mean(np.all(np.abs(edge - colour) < 40, axis=1)) > 0.8, idx
    r = run_cli("detect", str(photo()), "--detector", str(onnx_model()))
    scene = tmp_path / "scene.json"
    scene.write_text(r.stdout)
    r2 = run_cli("describe", str(scene), "--label", "banana", "--point", "540,350")
    assert r2.stdout.strip() == said


def test_draw_a_scene_file_without_photo(tmp_path: Path) -> None:
    need_module("PIL")
    out = tmp_path / "scene.png"
    r = run_cli("draw", str(ROOT / "examples" / "ambiguous_scene.json"), "-t", "2", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "the right banana"
    assert out.stat().st_size > 1000


def test_image_cli_errors_are_one_line(tmp_path: Path) -> None:
    missing = run_cli("describe", str(tmp_path / "nope.jpg"), "-t", "0", "--detector", "x.onnx")
    assert missing.returncode == 2 and "does not exist" in missing.stderr
    assert len(missing.stderr.strip().splitlines()) == 1
    need_module("PIL")
    from PIL import Image

    img = tmp_path / "blank.png"
    Image.new("RGB", (32, 32)).save(img)
    env = {k: v for k, v in os.environ.items() if k != "REFEXP_DETECTOR"}
    r = subprocess.run(
        [sys.executable, "-m", "refexp", "describe", str(img), "-t", "0"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert r.returncode == 2 and "no detector" in r.stderr


def test_draw_marks_every_object_a_position_mentions(tmp_path: Path) -> None:
    need_module("PIL")
    from PIL import Image

    from refexp.research.draw import PEER_COLOUR, TARGET_COLOUR, draw_expression

    boxes = [[40, 200, 100, 260], [300, 200, 360, 260], [560, 200, 620, 260]]
    labels = ["cup", "cup", "cup"]
    e = refexp.describe(boxes, labels, 0, image_size=(640, 480))
    assert e.form == "position" and e.text == "the leftmost cup"
    draw_expression(None, boxes, labels, e, tmp_path / "p.png", image_size=(640, 480))
    im = np.asarray(Image.open(tmp_path / "p.png").convert("RGB")).astype(int)
    for idx, colour in ((0, TARGET_COLOUR), (1, PEER_COLOUR), (2, PEER_COLOUR)):
        x0, y0, _, y1 = boxes[idx]
        edge = im[y0 + 1 : y1 - 1, x0 + 1]
        assert np.mean(np.all(np.abs(edge - colour) < 40, axis=1)) > 0.8, idx


def test_the_readme_lists_the_words_said_on_the_photos() -> None:
    need_module("onnxruntime")
    sys.path.insert(0, str(ROOT / "benches"))
    try:
        import photos
    finally:
        sys.path.pop(0)
    rows = photos.rows(photo().parent, onnx_model())
    assert len(rows) >= 4
    readme = (ROOT / "README.md").read_text().splitlines()
    for row in rows:
        assert row in readme, row
