"""The 2.5VRD loader (counts, same-distance negatives, mirroring), the multi-label sigmoid RPN
(training set, the engine's path against torch, metadata checks) and mirror equivariance by
construction (the tied networks, the bundled model, the benchmark)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import refexp
from refexp import ModelError
from refexp.data.annotations import load_25vrd, load_images, split_of
from refexp.research.train.datasets import mirror_images, rin_set, rpn_multilabel_set

from conftest import need_module, need_shared

R = {k: i for i, k in enumerate(refexp.RELATIONS)}
SWAP = [R[k] for k in ("left_of", "right_of", "on_top_of", "at_bottom_of", "in_front_of", "behind")]


def write_25vrd(root: Path) -> None:
    """Two train images and one validation image in 2.5VRD's CSV layout."""
    (root / "class_names.csv").write_text("/m/cup,Cup\n/m/book,Book\n")
    objects = [
        ("a", 0, "/m/cup", 0.1, 0.2, 0.5, 0.7),
        ("a", 1, "/m/book", 0.4, 0.6, 0.3, 0.5),
        ("b", 0, "/m/cup", 0.1, 0.2, 0.1, 0.2),
        ("b", 1, "/m/cup", 0.5, 0.6, 0.1, 0.2),
        ("b", 2, "/m/book", 0.7, 0.9, 0.1, 0.3),
    ]
    pairs = [
        ("a", 0, "a", 1, 1),  # cup closer than the book
        ("b", 0, "b", 1, 3),  # about the same
        ("b", 0, "b", 2, 0),  # not sure: dropped
        ("b", 1, "b", 2, -1),  # no majority: dropped
    ]
    head_o = ["image_id", "object_id", "entity", "xmin", "xmax", "ymin", "ymax"]
    head_p = ["image_id_1", "object_id_1", "image_id_2", "object_id_2", "distance"]
    for part, objs, prs in (("train", objects, pairs), ("validation", [], [])):
        with open(root / f"{part}_objects.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(head_o)
            w.writerows(objs)
        with open(root / f"{part}_pairs.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow([*head_p, "occlusion", "raw_distance", "raw_occlusion"])
            w.writerows([(*p, 0, "", "") for p in prs])


def test_25vrd_loader_on_a_fixture(tmp_path: Path) -> None:
    write_25vrd(tmp_path)
    ims = {im.name: im for im in load_25vrd(tmp_path, "train")}
    assert set(ims) == {"train/a", "train/b"}
    a, b = ims["train/a"], ims["train/b"]
    assert a.labels == ["cup", "book"]
    assert np.allclose(a.boxes[0], [0.1, 0.5, 0.1, 0.2])  # (x, y, w, h) from xmin, xmax, ...
    # distance 1: object 1 in front of object 2, and object 2 behind object 1.
    assert a.relations == {(0, 1, R["in_front_of"]), (1, 0, R["behind"])} and not a.negatives
    # distance 3: both relations false, both ways; 0 and -1 are dropped.
    assert not b.relations
    assert b.negatives == {
        (i, j, r) for i, j in ((0, 1), (1, 0)) for r in (R["in_front_of"], R["behind"])
    }
    assert a.covers == frozenset({R["in_front_of"], R["behind"]})
    # The format is detected from the folder.
    assert len(load_images(tmp_path, None, "train")) == 2
    # Mirroring keeps depth and swaps nothing here.
    (m,) = mirror_images([a])
    assert m.relations == a.relations and np.allclose(
        m.boxes[:, 0], 1 - a.boxes[:, 0] - a.boxes[:, 2]
    )


def test_25vrd_on_the_shared_data() -> None:
    root = need_shared("data", "25vrd")
    train, test = load_25vrd(root, "train"), load_25vrd(root, "test")
    names = {im.name for im in train} & {im.name for im in test}
    assert not names  # no image in both
    assert all(im.name.startswith("validation/") for im in test)
    assert all(split_of(im.name.split("/")[1], 2) == "test" for im in test)
    clear = sum(len(im.relations) for im in test) // 2
    same = sum(len(im.negatives) for im in test) // 4
    # Half of the 1,200 validation images; their 5,041 clear and 394 same-distance pairs.
    assert 500 < len(test) < 700 and 2000 < clear < 3000 and 100 < same < 300
    assert 9000 < len(train) and sum(len(im.relations) for im in train) > 20000
    # The same-distance negatives reach the RIN set as uninformative rows.
    rows = rin_set(test[:200], mirror=False, balance=False)
    front = rows.relation == R["in_front_of"]
    assert (rows.y[front] == 0).any() and (rows.y[front] == 1).any()


def test_multilabel_set_labels() -> None:
    from refexp.data.annotations import AnnotatedImage

    boxes = np.array([[0.1, 0.4, 0.1, 0.1], [0.5, 0.4, 0.1, 0.1]], np.float32)
    im = AnnotatedImage("x", 1, 1, boxes, ["cup", "book"], {(0, 1, R["left_of"])})
    s = rpn_multilabel_set([im], mirror=False, geometric=False)
    by_pair = {tuple(x): y for x, y in zip(s.x.tolist(), s.y)}
    y01 = by_pair[tuple(np.concatenate([boxes[0], boxes[1]]).tolist())]
    y10 = by_pair[tuple(np.concatenate([boxes[1], boxes[0]]).tolist())]
    # Annotated left: left present, right absent; the converse for the reversed pair.
    assert y01[R["left_of"]] == 1 and y01[R["right_of"]] == 0
    assert y10[R["right_of"]] == 1 and y10[R["left_of"]] == 0
    assert np.isnan(y01[R["behind"]]) and np.isnan(y01[R["on_top_of"]])
    # The centre rule proves more absences: the cup is not above nor below... only where
    # the centres differ; here they are level, so "on top of" and "at the bottom of" are
    # both absent.
    g = rpn_multilabel_set([im], mirror=False, geometric=True)
    yg = {tuple(x): y for x, y in zip(g.x.tolist(), g.y)}[tuple(np.concatenate(boxes).tolist())]
    assert yg[R["on_top_of"]] == 0 and yg[R["at_bottom_of"]] == 0 and np.isnan(yg[R["behind"]])


def tied_model(seed: int, output: str = "sigmoid") -> tuple[refexp.Model, object, object]:
    need_module("torch")
    import torch

    from refexp.research.train.fit import FitConfig, build_rin, build_rpn, to_model

    cfg = FitConfig(mirror=True, rpn_output=output)
    torch.manual_seed(seed)
    rpn, rin = build_rpn(cfg), build_rin(cfg)
    for net in (rpn, rin):
        for p in net.parameters():
            torch.nn.init.normal_(p, std=0.6)
    return to_model(rpn, rin, {"source": "test"}, cfg), rpn, rin


def mirrored(b: np.ndarray) -> np.ndarray:
    m = b.copy()
    m[:, 0] = 1 - b[:, 0] - b[:, 2]
    return m


def test_tied_networks_are_mirror_equivariant_and_match_torch() -> None:
    from refexp.research.train.fit import predict

    rng = np.random.default_rng(4)
    t = rng.uniform(0, 0.5, (2000, 4)).astype(np.float32)
    r = rng.uniform(0, 0.5, (2000, 4)).astype(np.float32)
    rels = rng.integers(0, 6, 2000)
    for output in ("sigmoid", "softmax"):
        model, rpn, rin = tied_model(7, output)
        assert model.mirror_equivariant and model.multi_label == (output == "sigmoid")
        p = model.presence(t, r, box_format="xywh")
        pm = model.presence(mirrored(t), mirrored(r), box_format="xywh")
        assert np.abs(p[:, SWAP] - pm).max() < 1e-5
        c = model.informativeness(t, r, rels, box_format="xywh")
        cm = model.informativeness(
            mirrored(t), mirrored(r), [SWAP[k] for k in rels], box_format="xywh"
        )
        assert np.abs(c - cm).max() < 1e-5
        # The engine's path (sigmoid or softmax last) against torch.
        x = np.concatenate([t, r], 1)
        assert np.abs(p - predict(rpn, x, "rpn", output)).max() < 1e-5
        xr = np.concatenate([x, np.eye(6, dtype=np.float32)[rels]], 1)
        assert np.abs(c - predict(rin, xr, "rin")).max() < 1e-5
    # Several relations can pass T at once with a sigmoid RPN, never with a softmax one.
    sig = tied_model(7, "sigmoid")[0].presence(t, r, box_format="xywh")
    assert ((sig > 0.5).sum(1) > 1).any()


def test_metadata_must_match_the_networks() -> None:
    model, _, _ = tied_model(3)
    rpn, rin = model.layers("rpn"), model.layers("rin")
    # Declared sigmoid over a softmax network, and the reverse.
    soft_rpn = [*rpn[:-1], (rpn[-1][0], rpn[-1][1], "softmax")]
    with pytest.raises(ModelError, match="sigmoid"):
        refexp.Model.from_layers(soft_rpn, rin, {"rpn_output": "sigmoid"})
    with pytest.raises(ModelError, match="softmax"):
        refexp.Model.from_layers(rpn, rin, {"rpn_output": "softmax"})
    with pytest.raises(ModelError, match="rpn_output"):
        refexp.Model.from_layers(rpn, rin, {"rpn_output": "relu"})
    # Declared mirror symmetry that the weights do not have.
    w, b, act = rpn[0]
    broken = [(w + np.float32(0.3) * (np.arange(w.size).reshape(w.shape) % 3), b, act), *rpn[1:]]
    with pytest.raises(ModelError, match="mirror"):
        refexp.Model.from_layers(broken, rin, {"mirror": "equivariant"})
    # The same file read back keeps both declarations.
    back = refexp.Model.from_bytes(model.to_bytes())
    assert back.multi_label and back.mirror_equivariant


def test_the_bundled_model_mirrors_exactly() -> None:
    m = refexp.Model.default()
    assert m.mirror_equivariant
    rng = np.random.default_rng(11)
    t = rng.uniform(0, 0.5, (5000, 4)).astype(np.float32)
    r = rng.uniform(0, 0.5, (5000, 4)).astype(np.float32)
    p = m.presence(t, r, box_format="xywh")
    pm = m.presence(mirrored(t), mirrored(r), box_format="xywh")
    assert np.abs(p[:, SWAP] - pm).max() < 1e-5
