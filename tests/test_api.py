"""The public Python API: inputs in every accepted form, results, and every bad-input path."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import refexp
from refexp import InputError, RefexpError

from conftest import AMBIGUOUS_SCENE, need_module

B, L, SIZE = AMBIGUOUS_SCENE["boxes"], AMBIGUOUS_SCENE["labels"], AMBIGUOUS_SCENE["image_size"]


def xyxy_to(fmt: str, b: np.ndarray) -> np.ndarray:
    x1, y1, x2, y2 = b.T
    if fmt == "xywh":
        return np.stack([x1, y1, x2 - x1, y2 - y1], 1)
    if fmt == "cxcywh":
        return np.stack([(x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1], 1)
    return b


@pytest.mark.parametrize("fmt", ["xyxy", "xywh", "cxcywh"])
def test_box_formats_agree(toy_model: refexp.Model, fmt: str) -> None:
    b = xyxy_to(fmt, np.array(B, dtype=np.float64))
    want = refexp.describe_all(B, L, image_size=SIZE, model=toy_model)
    got = refexp.describe_all(b, L, image_size=SIZE, box_format=fmt, model=toy_model)
    assert [e.text for e in got] == [e.text for e in want]


def test_pixels_with_image_size_equal_normalised(toy_model: refexp.Model) -> None:
    norm = np.array(B, dtype=np.float32) / np.array(SIZE * 2, dtype=np.float32)
    a = refexp.describe(B, L, 2, image_size=SIZE, model=toy_model)
    b = refexp.describe(norm, L, 2, model=toy_model)
    assert a.text == b.text and a.reference == b.reference


def test_inputs_numpy_lists_tuples_float64_int_and_torch(toy_model: refexp.Model) -> None:
    base = refexp.describe(B, L, 1, image_size=SIZE, model=toy_model)
    arr = np.array(B)
    for boxes in (
        arr,
        arr.astype(np.float32),
        arr.astype(np.int64),
        tuple(map(tuple, B)),
        np.asfortranarray(arr),
        np.asfortranarray(arr.astype(np.float32)),
        np.repeat(arr.astype(np.float32), 2, axis=0)[::2],  # float32, not contiguous
        arr[::1, :],
    ):
        assert refexp.describe(boxes, L, 1, image_size=SIZE, model=toy_model) == base
    assert refexp.describe(B, np.array(L), np.int64(1), image_size=SIZE, model=toy_model) == base
    need_module("torch")
    import torch

    tb = torch.tensor(B, dtype=torch.float32, requires_grad=True)
    assert refexp.describe(tb, L, 1, image_size=SIZE, model=toy_model) == base


def test_integer_labels_with_names(toy_model: refexp.Model) -> None:
    vocab = sorted(set(L))
    ids = [vocab.index(x) for x in L]
    base = refexp.describe(B, L, 0, image_size=SIZE, model=toy_model)
    assert (
        refexp.describe(B, ids, 0, image_size=SIZE, names=vocab, model=toy_model).text == base.text
    )
    as_dict = {i: n for i, n in enumerate(vocab)}
    assert (
        refexp.describe(B, np.array(ids), 0, image_size=SIZE, names=as_dict, model=toy_model).text
        == base.text
    )


def test_expression_fields(dogan_model: refexp.Model) -> None:
    e = refexp.describe(B, L, 2, image_size=SIZE, model=dogan_model, method="learned")
    assert isinstance(e, refexp.Expression)
    assert str(e) == e.text and e.text.startswith("the banana ")
    assert e.target == 2 and e.target_label == "banana" and e.method == "learned"
    assert e.form == "relation" and e.references == (e.reference,) and e.lead is None
    assert e.relation in refexp.RELATIONS and e.relations == (e.relation,)
    assert e.reference is not None and e.reference_label == L[e.reference]
    assert (
        e.text
        == f"the banana {refexp.PHRASES[refexp.RELATIONS.index(e.relation)]} the {L[e.reference]}"
    )
    assert e.presence is not None and 0.5 < e.presence <= 1
    assert e.informativeness is not None and 0 <= e.informativeness <= 1
    assert e.found and isinstance(e.unique, bool)
    d = e.to_dict()
    assert d["text"] == e.text and d["relations"] == e.relations and set(d) >= {"unique", "found"}
    assert set(d) >= {"form", "lead", "references", "position", "personal"}
    # The default method is the checked speaker: the same object, checked words.
    c = refexp.describe(B, L, 2, image_size=SIZE, model=dogan_model)
    assert c.method == "checked" and c.target == 2 and c.unique
    assert c.lead is not None and c.lead > refexp.DEFAULT_MIN_LEAD
    assert c.to_dict()["form"] == c.form in ("relation", "position", "relations")
    assert repr(e).startswith("Expression('the banana")
    k = refexp.describe(B, L, 2, image_size=SIZE, model=dogan_model, method="krreg")
    assert k.method == "krreg" and k.informativeness is None


def test_one_object_and_labels_with_underscores(toy_model: refexp.Model) -> None:
    e = refexp.describe([[0.1, 0.1, 0.5, 0.5]], ["sports_ball"], 0, model=toy_model)
    assert e.text == "the sports ball" and e.unique and e.reference is None and e.relation is None
    for m in refexp.METHODS:
        assert refexp.describe([[0.1, 0.1, 0.5, 0.5]], ["cup"], 0, model=toy_model, method=m).found


def test_threshold_changes_candidates(toy_model: refexp.Model) -> None:
    # With T just below 1 nearly nothing is present: the target falls back to its bare label.
    e = refexp.describe(B, L, 3, image_size=SIZE, model=toy_model, threshold=0.999999)
    assert e.text == "the apple" and e.unique


def test_default_model_error_says_how_to_load(monkeypatch: pytest.MonkeyPatch) -> None:
    import refexp.model as mod

    monkeypatch.setattr(mod, "_default", None)
    monkeypatch.setattr(mod, "DEFAULT_MODEL_FILE", "missing.safetensors")
    with pytest.raises(refexp.ModelNotFoundError, match=r"refexp\.Model"):
        refexp.Model.default()
    with pytest.raises(RefexpError):
        refexp.describe(B, L, 0, image_size=SIZE)


BAD = [
    # (boxes, labels, t, kwargs, message fragment)
    ([], [], 0, {}, "empty"),
    ([[0.1, 0.1, 0.2]], ["a"], 0, {}, r"shape \(N, 4\)"),
    ([0.1, 0.1, 0.2, 0.2], ["a"], 0, {}, r"shape \(N, 4\), got shape \(4,\)"),
    ([[[0.1, 0.1, 0.2, 0.2]]], ["a"], 0, {}, r"\(1, 1, 4\)"),
    ([["a", "b", "c", "d"]], ["a"], 0, {}, "numbers"),
    ([[0.1, 0.1], [0.2, 0.2, 0.3, 0.3]], ["a", "b"], 0, {}, "array-like"),
    ([[math.nan, 0.1, 0.2, 0.2]], ["a"], 0, {}, "NaN"),
    ([[math.inf, 0.1, 0.2, 0.2]], ["a"], 0, {}, "infinity"),
    ([[0.5, 0.5, 0.2, 0.2]], ["a"], 0, {}, "negative width"),
    ([[0.1, 0.1, -0.2, 0.2]], ["a"], 0, {"box_format": "xywh"}, "negative"),
    ([[10, 10, 50, 50]], ["a"], 0, {}, "image_size"),
    ([[10, 10, 5000, 50]], ["a"], 0, {"image_size": (640, 480)}, "outside the image"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], 0, {"image_size": (0, 480)}, "image_size"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], 0, {"image_size": (640,)}, "image_size"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], 0, {"image_size": "big"}, "image_size"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a", "b"], 0, {}, "same length"),
    ([[0.1, 0.1, 0.2, 0.2]], "a", 0, {}, "not one string"),
    ([[0.1, 0.1, 0.2, 0.2]], [1], 0, {}, "names="),
    ([[0.1, 0.1, 0.2, 0.2]], [None], 0, {}, "labels must be"),
    ([[0.1, 0.1, 0.2, 0.2]], [5], 0, {"names": ["a"]}, "id 5"),
    ([[0.1, 0.1, 0.2, 0.2]], ["cup"], 0, {"names": ["a"]}, "integers"),
    ([[0.1, 0.1, 0.2, 0.2]], [" _ "], 0, {}, "empty"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], 1, {}, "out of range"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], -1, {}, "non-negative"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], 0.0, {}, "integer"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], True, {}, "bool"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], 0, {"box_format": "yxyx"}, "box_format"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], 0, {"method": "greedy"}, "method"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], 0, {"threshold": 1.5}, "threshold"),
    ([[0.1, 0.1, 0.2, 0.2]], ["a"], 0, {"threshold": math.nan}, "threshold"),
]


@pytest.mark.parametrize(("boxes", "labels", "t", "kw", "msg"), BAD)
def test_bad_input_raises_input_error(
    toy_model: refexp.Model, boxes: object, labels: object, t: object, kw: dict, msg: str
) -> None:
    with pytest.raises(InputError, match=msg) as info:
        refexp.describe(boxes, labels, t, model=toy_model, **kw)
    assert isinstance(info.value, ValueError) and isinstance(info.value, RefexpError)
    if type(t) is int and t == 0 and "threshold" not in kw and "method" not in kw:
        with pytest.raises(InputError, match=msg):
            refexp.describe_all(boxes, labels, model=toy_model, **kw)


def test_too_many_objects(toy_model: refexp.Model) -> None:
    n = refexp.MAX_OBJECTS + 1
    with pytest.raises(InputError, match="at most"):
        refexp.describe(np.full((n, 4), 0.1), ["a"] * n, 0, model=toy_model)


def test_raw_networks(toy_model: refexp.Model) -> None:
    t = np.array([[0.1, 0.1, 0.2, 0.2], [0.5, 0.5, 0.1, 0.1]], dtype=np.float32)
    r = t[::-1].copy()
    p = toy_model.presence(t, r, box_format="xywh")
    assert p.shape == (2, 6) and p.dtype == np.float32
    assert np.allclose(p.sum(1), 1, atol=1e-5)
    c = toy_model.informativeness(t, r, ["left_of", 5], box_format="xywh")
    assert c.shape == (2,) and ((c >= 0) & (c <= 1)).all()
    assert toy_model.presence(np.zeros((0, 4)), np.zeros((0, 4))).shape == (0, 6)
    with pytest.raises(InputError, match="same length"):
        toy_model.presence(t, r[:1], box_format="xywh")
    with pytest.raises(InputError, match="relation"):
        toy_model.informativeness(t, r, ["near", 0], box_format="xywh")
    with pytest.raises(InputError, match="out of range"):
        toy_model.informativeness(t, r, [0, 6], box_format="xywh")
    with pytest.raises(InputError, match="same length"):
        toy_model.informativeness(t, r, [0], box_format="xywh")
    with pytest.raises(InputError, match="reference box 0"):
        toy_model.presence(t, [[0.1, 0.1, math.nan, 0.1], [0, 0, 0, 0]], box_format="xywh")


def test_parallel_switch_does_not_change_results(toy_model: refexp.Model) -> None:
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 0.8, (80, 2))
    boxes = np.concatenate([xy, rng.uniform(0, 0.2, (80, 2))], 1)
    labels = [["cup", "book", "plate"][i % 3] for i in range(80)]
    on = refexp.describe_all(boxes, labels, box_format="xywh", model=toy_model)
    refexp.set_parallel(False)
    try:
        assert not refexp.parallel_enabled()
        off = refexp.describe_all(boxes, labels, box_format="xywh", model=toy_model)
    finally:
        refexp.set_parallel(True)
    assert on == off


def test_expressions_and_models_pickle_and_hash(toy_model: refexp.Model) -> None:
    import pickle

    said = refexp.describe_all(B, L, image_size=SIZE, model=toy_model)
    said += [
        refexp.describe(B, L, 2, image_size=SIZE, model=toy_model, method=m)
        for m in ("learned", "krreg")
    ]
    for e in said:
        back = pickle.loads(pickle.dumps(e))
        assert back == e and hash(back) == hash(e) and back.to_dict() == e.to_dict()
    assert len(set(said)) == len({e.text + e.method for e in said})
    m = pickle.loads(pickle.dumps(refexp.Model.default()))
    assert m.content_hash == refexp.Model.default().content_hash and m.path is not None
    t = pickle.loads(pickle.dumps(toy_model))
    assert t.content_hash == toy_model.content_hash and t.path is None
    assert refexp.describe(B, L, 2, image_size=SIZE, model=t) == said[2]


@pytest.mark.parametrize("method", ["checked", "learned", "krreg"])
def test_describe_all_says_what_describe_says_for_each_target(method: str) -> None:
    # describe_all shares work between targets (per class for the checked speaker, all
    # pairs for the learned method): the words must not change.
    rng = np.random.default_rng(0)
    for _ in range(60):
        n = int(rng.integers(2, 25))
        xy = rng.random((n, 2)) * 0.8
        boxes = np.hstack([xy, xy + 0.02 + rng.random((n, 2)) * 0.18])
        labels = [["cup", "book", "plate"][int(k)] for k in rng.integers(0, 3, n)]
        every = refexp.describe_all(boxes, labels, method=method)
        assert every == [refexp.describe(boxes, labels, t, method=method) for t in range(n)]


def test_a_missing_extra_is_one_error_that_names_it(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import sys

    from refexp.detect import load_image
    from refexp.research.draw import draw_expression
    from refexp.research.evaluate import plot_report

    for module in ("PIL", "PIL.Image", "matplotlib", "pyarrow", "pyarrow.parquet"):
        monkeypatch.setitem(sys.modules, module, None)  # import raises ImportError
    cases = [
        (lambda: load_image("x.jpg"), "detect"),
        (lambda: draw_expression(None, [[0, 0, 1, 1]], ["cup"], None, None), "viz"),
        (lambda: plot_report({"tables": {}}, tmp_path / "p.png"), "viz"),
        (lambda: refexp.annotate(tmp_path / "s.jsonl", tmp_path / "o.parquet"), "annotate"),
    ]
    (tmp_path / "s.jsonl").write_text("")
    for call, extra in cases:
        wanted = rf"pip install 'refexp\[{extra}\]'"
        with pytest.raises(refexp.MissingExtraError, match=wanted) as e:
            call()
        assert e.value.extra == extra and isinstance(e.value, ImportError)


def test_a_prepared_scene_answers_as_the_functions_do() -> None:
    rng = np.random.default_rng(4)
    for _ in range(30):
        n = int(rng.integers(1, 15))
        xy = rng.random((n, 2)) * 600
        boxes = np.hstack([xy, xy + 10 + rng.random((n, 2)) * 30])
        labels = [["cup", "book", "plate"][int(k)] for k in rng.integers(0, 3, n)]
        kw = {"image_size": (640.0, 640.0)}
        scene = refexp.Scene(boxes, labels, **kw)
        assert len(scene) == n and scene.labels == labels
        for method in ("checked", "learned", "krreg"):
            every = refexp.describe_all(boxes, labels, method=method, **kw)
            assert scene.describe_all(method=method) == every
            for t in range(n):
                assert scene.describe(t, method=method) == every[t]
        e = scene.describe(0, frame="facing")
        assert e == refexp.describe(boxes, labels, 0, frame="facing", **kw)
        if e.found:
            assert scene.resolve(e, frame="facing") == refexp.resolve(
                e, boxes, labels, frame="facing", **kw
            )
    with pytest.raises(InputError, match="NaN"):
        refexp.Scene([[0, 0, math.nan, 1]], ["cup"])
    with pytest.raises(InputError, match="out of range"):
        refexp.Scene([[0, 0, 0.5, 0.5]], ["cup"]).describe(3)


def test_label_objects_kept_between_calls_say_what_labels_read_afresh_say() -> None:
    """The labels of recent calls are kept by their ``str`` object: the words are those of
    labels read afresh (given by id with ``names=``), an object's text is never taken for
    another's (the objects here are made anew, so addresses come back with other texts), and
    the objects kept are let go again (memory stays bounded)."""
    rng = np.random.default_rng(7)
    kinds = ["cup", "Coffee_Mug", " sports  ball ", "Straße", "STRASSE", "book"]
    probe = "".join(["pro", "be"])  # made here: no other reference to it
    base = sys.getrefcount(probe)
    two = [[0.1, 0.1, 0.2, 0.2], [0.5, 0.5, 0.6, 0.6]]
    assert refexp.describe(two, [probe, probe], 0).target_label == "probe"
    assert sys.getrefcount(probe) == base + 1
    for k in range(400):
        n = int(rng.integers(2, 9))
        xy = rng.random((n, 2)) * 0.8
        boxes = np.hstack([xy, xy + 0.05 + rng.random((n, 2)) * 0.1])
        texts = [
            f"thing {k % 300}" if i % 3 == 0 else kinds[int(rng.integers(0, len(kinds)))]
            for i in range(n)
        ]
        made = ["".join(list(s)) for s in texts]
        vocab = sorted(set(texts))
        ids = [vocab.index(s) for s in texts]
        for t in range(n):
            e = refexp.describe(boxes, made, t)
            assert e == refexp.describe(boxes, ids, t, names=vocab)
            assert e.target_label == " ".join(texts[t].replace("_", " ").split())
    assert sys.getrefcount(probe) == base


SETTINGS = [
    {},
    {"method": "learned"},
    {"method": "krreg"},
    {"method": "learned", "threshold": 0.3},
    {"frame": "facing", "personal": True},
    {"view": "table", "min_lead": None},
    {"min_lead": 0.4, "sigma": 0.2},
]


@pytest.mark.filterwarnings("ignore::refexp.LearnedMethodWarning")
@pytest.mark.parametrize("settings", SETTINGS, ids=lambda s: ",".join(s) or "defaults")
def test_the_loops_call_read_by_the_compiled_module_says_what_the_full_path_says(
    toy_model: refexp.Model, settings: dict[str, Any]
) -> None:
    from refexp import _refexp

    rng = np.random.default_rng(11)
    given = _refexp.learned_warned()
    try:
        for k in range(12):
            n = int(rng.integers(2, 9))
            xy = rng.random((n, 2)) * 0.8
            b = np.hstack([xy, xy + 0.05 + rng.random((n, 2)) * 0.15]).astype(np.float32)
            labels = [("cup", "bowl", "book")[int(rng.integers(0, 3))] for _ in range(n)]
            scene = refexp.Scene(b, labels)
            for model in (None, toy_model):
                # The bundled model's learned calls are read by the compiled module only
                # once the warning was given: both ways are taken.
                _refexp.set_learned_warned(k % 2 == 1)
                for t in range(n):
                    # A scene keyword makes the Python function look at the call in full.
                    full = refexp.describe(b, labels, t, model=model, box_format="xyxy", **settings)
                    opts = refexp.Options(**settings)
                    assert refexp.describe(b, labels, t, model=model, **settings) == full
                    assert refexp.describe(b.tolist(), labels, t, model=model, **settings) == full
                    assert refexp.describe(b, labels, t, model=model, options=opts) == full
                    assert scene.describe(t, model=model, **settings) == full
                    assert scene.describe(t, model=model, options=opts) == full
        # It reads these calls, and leaves to Python what Python must look at.
        _refexp.set_learned_warned(True)
        m = refexp.Model.default()
        opts = refexp.Options(**settings)
        assert _refexp.describe_plain(m, None, b, labels, 0, settings) is not None
        assert _refexp.describe_plain(m, opts, b, labels, 0, {}) is not None
        assert scene._core.describe_plain(m, None, 0, settings) is not None
        for model, options, boxes, labs, target, kw in (
            (None, None, b, labels, 0, settings),  # the bundled model, not yet loaded
            ("toy", None, b, labels, 0, settings),  # not a refexp.Model
            (m, None, b, tuple(labels), 0, settings),  # labels not a list
            (m, None, b.astype(np.float64).view(np.matrix), labels, 0, settings),  # a subclass
            (m, None, b, labels, None, settings),  # the target as t=
            (m, None, b, labels, 0, {**settings, "image_size": (1, 1)}),  # a scene keyword
            (m, None, b, labels, 0, {**settings, "margin": 0.3}),  # an old name
            (m, opts, b, labels, 0, {"sigma": 0.2}),  # settings beside options
            (m, "checked", b, labels, 0, {}),  # options not an Options
        ):
            assert _refexp.describe_plain(model, options, boxes, labs, target, kw) is None
        _refexp.set_learned_warned(False)
        said = _refexp.describe_plain(m, None, b, labels, 0, {"method": "learned"})
        assert said is None  # the warning is Python's to give
        # Other networks never warn: once Python has found that, their calls are read too.
        refexp.describe(b, labels, 0, model=toy_model, method="learned", box_format="xyxy")
        assert _refexp.describe_plain(toy_model, None, b, labels, 0, {"method": "learned"})
    finally:
        _refexp.set_learned_warned(given)


@pytest.mark.filterwarnings("ignore::refexp.LearnedMethodWarning")
def test_settings_named_by_strings_made_at_run_time_are_read_as_literals_are(
    toy_model: refexp.Model,
) -> None:
    # A keyword's name in code is an interned str, which the compiled module matches by
    # identity; names and values read from a file or a ROS parameter are not interned, and
    # must be read the same by their text.
    from refexp import _refexp

    made = {"".join(["met", "hod"]): "".join(["lear", "ned"]), "".join(["thres", "hold"]): 0.3}
    assert all(k is not sys.intern(k) for k in made)
    assert made["method"] is not sys.intern(made["method"])
    rng = np.random.default_rng(5)
    xy = rng.random((9, 2)) * 0.8
    b = np.hstack([xy, xy + 0.05 + rng.random((9, 2)) * 0.15]).astype(np.float32)
    labels = ["cup", "bowl", "cup", "book", "cup", "bowl", "book", "cup", "bowl"]
    for t in range(len(labels)):
        want = refexp.describe(b, labels, t, model=toy_model, method="learned", threshold=0.3)
        assert refexp.describe(b, labels, t, model=toy_model, **made) == want
    # Read by the compiled module (the toy networks are known not to be the bundled ones
    # once Python has looked at them, above).
    said = _refexp.describe_plain(toy_model, None, b, labels, 0, made)
    assert said == refexp.describe(b, labels, 0, model=toy_model, method="learned", threshold=0.3)
    wrong = {"".join(["met", "hod"]): "".join(["lea", "rnt"])}
    with pytest.raises(refexp.InputError, match="method must be"):
        refexp.describe(b, labels, 0, model=toy_model, **wrong)
