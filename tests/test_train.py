"""Training data builders (counts, balance, the uninformative rule, mirroring, splits by image),
the Visual Genome loader on a fixture in the real schema, export parity torch vs Rust, and
seeded determinism."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import refexp
from refexp import InputError
from refexp.research.train import (
    AnnotatedImage,
    load_mapping,
    load_vg,
    load_vrd,
    mirror_images,
    rin_set,
    rpn_set,
    split_by_image,
)
from refexp.research.train.datasets import rules_of

from conftest import need_module, need_shared

R = {k: i for i, k in enumerate(refexp.RELATIONS)}


def toy_images() -> list[AnnotatedImage]:
    """Two images with known geometry: in each, a cup left of a book, a lamp behind both."""
    ims = []
    for n in range(2):
        boxes = np.array(
            [[0.05, 0.5, 0.1, 0.1], [0.4, 0.5, 0.3, 0.2], [0.2, 0.05, 0.1, 0.1]], np.float32
        )
        rels = {(0, 1, R["left_of"]), (2, 1, R["behind"]), (1, 0, R["right_of"])}
        ims.append(AnnotatedImage(f"im{n}", 100, 100, boxes, ["cup", "book", "lamp"], rels))
    return ims


def test_mirroring_swaps_left_and_right_only() -> None:
    im = toy_images()[0]
    (m,) = mirror_images([im])
    assert np.allclose(m.boxes[:, 0], 1 - im.boxes[:, 0] - im.boxes[:, 2])
    assert np.array_equal(m.boxes[:, 1:], im.boxes[:, 1:])
    assert m.relations == {(0, 1, R["right_of"]), (2, 1, R["behind"]), (1, 0, R["left_of"])}
    holds = rules_of(m.boxes)
    for s, o, r in m.relations:
        assert holds[s, o, r]


def test_rpn_set_counts_and_balance() -> None:
    ims = toy_images()
    full = rpn_set(ims, balance=False, mirror=True)
    # 3 triples per image, 2 images, doubled by mirroring
    assert len(full) == 12
    assert full.counts() == {
        **dict.fromkeys(refexp.RELATIONS, 0),
        "left_of": 4,
        "right_of": 4,
        "behind": 4,
    }
    assert full.x.shape == (12, 8)
    row = full.x[(full.y == R["left_of"])][0]
    assert np.allclose(row[:4], [0.05, 0.5, 0.1, 0.1]) or np.allclose(row[:4], [0.6, 0.5, 0.3, 0.2])
    with pytest.raises(ValueError):  # relations without examples cannot be balanced
        rpn_set(ims, balance=True)


def test_rin_set_uninformative_rule() -> None:
    ims = toy_images()[:1]
    s = rin_set(ims, balance=False, mirror=False)
    pos, neg = s.subset(s.y == 1), s.subset(s.y == 0)
    assert len(pos) == 3
    boxes = ims[0].boxes
    annotated = ims[0].relations
    holds = rules_of(boxes)
    expected = {
        (i, j, r)
        for i in range(3)
        for j in range(3)
        if i != j
        for r in range(6)
        if holds[i, j, r] and (i, j, r) not in annotated
    }
    assert len(neg) == len(expected) > 0
    got = {
        (
            int(np.flatnonzero((boxes == x[:4]).all(1))[0]),
            int(np.flatnonzero((boxes == x[4:8]).all(1))[0]),
            int(x[8:].argmax()),
        )
        for x in neg.x
    }
    assert got == expected
    assert (neg.relation == neg.x[:, 8:].argmax(1)).all()


def test_rin_set_balances_per_relation() -> None:
    rng = np.random.default_rng(1)
    ims = []
    for n in range(30):  # random scenes, every relation annotated where its rule holds
        b = np.concatenate([rng.uniform(0, 0.6, (6, 2)), rng.uniform(0.05, 0.4, (6, 2))], 1)
        b = b.astype(np.float32)
        holds = rules_of(b)
        rels = {
            (i, j, r)
            for i in range(6)
            for j in range(6)
            if i != j
            for r in range(6)
            if holds[i, j, r] and rng.random() < 0.3
        }
        ims.append(AnnotatedImage(f"s{n}", 1, 1, b, ["x"] * 6, rels))
    s = rin_set(ims, seed=3)
    counts = s.counts()
    assert len(set(counts.values())) == 1
    for r in range(6):
        sel = s.relation == r
        assert s.y[sel].sum() * 2 == sel.sum()  # as many informative as uninformative
    assert rin_set(ims, seed=3).x.tobytes() == s.x.tobytes()  # seeded


def test_split_by_image_keeps_images_whole() -> None:
    ids = np.repeat(np.arange(50), 7)
    fold = split_by_image(ids, 10, seed=0)
    for i in range(50):
        assert len(set(fold[ids == i])) == 1
    assert sorted(set(fold.tolist())) == list(range(10))


def test_vg_loader_on_a_fixture(tmp_path: Path) -> None:
    rels = [
        {
            "image_id": 1,
            "relationships": [
                {
                    "predicate": "To The Left Of",
                    "subject": {
                        "object_id": 10,
                        "x": 10,
                        "y": 50,
                        "w": 20,
                        "h": 20,
                        "names": ["cup"],
                    },
                    "object": {"object_id": 11, "x": 60, "y": 40, "w": 30, "h": 30, "name": "book"},
                },
                {
                    "predicate": "ON",
                    "subject": {
                        "object_id": 12,
                        "x": 60,
                        "y": 10,
                        "w": 10,
                        "h": 10,
                        "names": ["pen"],
                    },
                    "object": {"object_id": 11, "x": 60, "y": 40, "w": 30, "h": 30, "name": "book"},
                },
                {
                    "predicate": "behind",
                    "subject": {
                        "object_id": 12,
                        "x": 60,
                        "y": 10,
                        "w": 10,
                        "h": 10,
                        "names": ["pen"],
                    },
                    "object": {
                        "object_id": 10,
                        "x": 10,
                        "y": 50,
                        "w": 20,
                        "h": 20,
                        "names": ["cup"],
                    },
                },
            ],
        },
        {"image_id": 2, "relationships": []},
    ]
    (tmp_path / "relationships.json").write_text(json.dumps(rels))
    (tmp_path / "image_data.json").write_text(
        json.dumps(
            [
                {"image_id": 1, "width": 100, "height": 100},
                {"image_id": 2, "width": 50, "height": 50},
            ]
        )
    )
    ims = load_vg(tmp_path)
    assert len(ims) == 1
    im = ims[0]
    assert im.labels == ["cup", "book", "pen"]
    assert np.allclose(im.boxes[0], [0.1, 0.5, 0.2, 0.2])
    assert im.relations == {(0, 1, R["left_of"]), (2, 0, R["behind"])}  # plain "on" unmapped


def vg_fixture(root: Path, images: int) -> None:
    """A Visual Genome folder: each image holds two cups left of a book."""
    rels, meta = [], []
    for iid in range(1, images + 1):
        book = {"x": 60, "y": 40, "w": 30, "h": 30, "name": "book"}
        cups = [{"x": 5 + 25 * k, "y": 45, "w": 10, "h": 10, "names": ["cup"]} for k in (0, 1)]
        rels.append(
            {
                "image_id": iid,
                "relationships": [
                    {"predicate": "left of", "subject": c, "object": book} for c in cups
                ],
            }
        )
        meta.append({"image_id": iid, "width": 100, "height": 100})
    (root / "relationships.json").write_text(json.dumps(rels))
    (root / "image_data.json").write_text(json.dumps(meta))


def test_vg_split_is_by_image_id_and_shared_by_eval(tmp_path: Path) -> None:
    from refexp.data.annotations import load_images, split_of

    vg_fixture(tmp_path, 60)
    train = {im.name for im in load_images(tmp_path, "vg", "train")}
    test = {im.name for im in load_images(tmp_path, "vg", "test")}
    every = {im.name for im in load_images(tmp_path, "vg", "all")}
    assert train.isdisjoint(test) and train | test == every and len(every) == 60
    assert test == {str(i) for i in range(1, 61) if split_of(i) == "test"}
    assert 1 <= len(test) <= 15
    with pytest.raises(InputError, match="split"):
        load_images(tmp_path, "vg", "validation")
    # `refexp eval --split test` sees the test images only (every image here is one scene).
    other = tmp_path / "other.safetensors"
    m = refexp.Model.default()
    rpn = m.layers("rpn")
    rpn[0] = (rpn[0][0] * np.float32(1.01), rpn[0][1], rpn[0][2])
    refexp.Model.from_layers(rpn, m.layers("rin")).save(other)
    out = tmp_path / "r.json"
    r = subprocess.run(
        [
            sys.executable, "-m", "refexp", "eval", "--data", str(tmp_path), "--format", "vg",
            "--split", "test", "--judge", str(other), "--bootstrap", "10", "--json", str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    report = json.loads(out.read_text())
    assert report["scenes"] == len(test) and report["targets"] == 2 * len(test)


def test_mappings_are_declared_data() -> None:
    for name in ("vrd", "vrd-with-on", "vg"):
        m = load_mapping(name)
        assert set(m.table.values()) == set(range(6))
    assert load_mapping("vrd").relation_of("on") is None
    assert load_mapping("vrd-with-on").relation_of("on") == R["on_top_of"]
    assert load_mapping("vg").relation_of("  To the LEFT of ") == R["left_of"]
    with pytest.raises(refexp.InputError):
        load_mapping("nope")


def test_vrd_loader_on_the_shared_data() -> None:
    root = need_shared("data", "vrd")
    ims = load_vrd(root, "test")
    assert 900 < len(ims) <= 1000
    n = sum(len(im.relations) for im in ims)
    assert 2000 < n < 2600
    for im in ims[:50]:
        assert (im.boxes >= 0).all() and (im.boxes[:, :2] + im.boxes[:, 2:] <= 1.02).all()
    # VRD's checked fact: "on the left of" subjects are mostly left of their objects
    left = [
        (im.boxes[s], im.boxes[o]) for im in ims for s, o, r in im.relations if r == R["left_of"]
    ]
    cx = np.array([(a[0] + a[2] / 2) < (b[0] + b[2] / 2) for a, b in left])
    assert cx.mean() > 0.9


def test_export_parity_and_determinism() -> None:
    need_module("torch")
    from refexp.research.train.fit import FitConfig, fit, predict, to_model

    rng = np.random.default_rng(0)
    x = rng.uniform(0, 0.5, (300, 8)).astype(np.float32)
    from refexp.research.train.datasets import PairSet

    y = rng.integers(0, 6, 300)
    rpn_data = PairSet(x, y, y, np.arange(300))
    xr = np.concatenate([x, np.eye(6, dtype=np.float32)[y]], 1)
    rin_data = PairSet(xr, (rng.random(300) > 0.5).astype(np.float32), y, np.arange(300))
    for bn in (False, True):
        cfg = FitConfig(seed=5, max_epochs=3, patience=2, progress=False, batchnorm=bn)
        rpn, _ = fit("rpn", rpn_data, rpn_data, cfg)
        rin, _ = fit("rin", rin_data, rin_data, cfg)
        model = to_model(rpn, rin, {"source": "test"})
        p = model.presence(x[:, :4], x[:, 4:], box_format="xywh")
        assert np.abs(p - predict(rpn, x, "rpn")).max() < 1e-5
        c = model.informativeness(x[:, :4], x[:, 4:], y, box_format="xywh")
        assert np.abs(c - predict(rin, xr, "rin")).max() < 1e-5
        rpn2, _ = fit("rpn", rpn_data, rpn_data, cfg)
        assert all(
            (a == b).all() for a, b in zip(rpn.state_dict().values(), rpn2.state_dict().values())
        )


def test_default_model_is_bundled_and_trained_on_vrd_and_25vrd() -> None:
    m = refexp.Model.default()
    assert m.metadata["dataset"] == "vrd+25vrd" and "metrics" in m.metadata
    assert m.multi_label and m.mirror_equivariant
    assert "--rpn-output sigmoid --mirror --exclusive-plane" in m.metadata["source"]
    assert m.layer_sizes == {"rpn": [8, 32, 16, 6], "rin": [14, 64, 16, 8, 1]}
    scene = [[0.05, 0.4, 0.1, 0.1], [0.5, 0.4, 0.1, 0.1], [0.8, 0.4, 0.1, 0.1]]
    labels = ["cup", "book", "cup"]
    e = refexp.describe(scene, labels, 0, box_format="xywh", method="learned")
    assert e.text == "the cup to the left of the book" and e.unique
    e = refexp.describe(scene, labels, 0, box_format="xywh")
    assert e.method == "checked" and e.unique and e.text == "the left cup"
    assert refexp.resolve(e, scene, labels, box_format="xywh").referent == 0
    # Written with sorted keys: the bytes round-trip exactly.
    path = Path(refexp.__file__).parent / "weights" / "default.safetensors"
    assert m.to_bytes() == path.read_bytes()


def test_the_learned_method_on_the_bundled_model_warns_once(toy_model: refexp.Model) -> None:
    import warnings

    from refexp import _refexp

    # Whether the warning was given is the compiled module's: put back as it was after.
    given = _refexp.learned_warned()
    scene = [[0.05, 0.4, 0.15, 0.5], [0.5, 0.4, 0.6, 0.5], [0.8, 0.4, 0.9, 0.5]]
    labels = ["cup", "book", "cup"]
    try:
        for kw in ({"box_format": "xyxy"}, {}):
            # Through the Python path (a scene keyword) and the compiled module's (none).
            _refexp.set_learned_warned(False)
            with pytest.warns(refexp.LearnedMethodWarning, match="method='checked'"):
                refexp.describe(scene, labels, 0, method="learned", **kw)
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                # Once per process, by either path; never for the checked speaker or for
                # other networks.
                refexp.describe(scene, labels, 0, method="learned")
                refexp.describe(scene, labels, 0, method="learned", box_format="xyxy")
                refexp.Scene(scene, labels).describe(0, method="learned")
                _refexp.set_learned_warned(False)
                refexp.describe(scene, labels, 0)
                refexp.describe(scene, labels, 0, method="learned", model=toy_model, **kw)
                refexp.describe(scene, labels, 0, method="learned", model=toy_model)
        _refexp.set_learned_warned(False)
        with pytest.warns(refexp.LearnedMethodWarning, match="method='checked'"):
            refexp.Scene(scene, labels).describe(0, options=refexp.Options(method="learned"))
    finally:
        _refexp.set_learned_warned(given)
