"""Property tests (hypothesis) over the public API.

Any input either gives a well-formed result or raises a `RefexpError` whose message is not
empty; never another exception, a panic or a crash. Same input, same output. The answers are
invariant where they should be: reordering the other objects, and mirroring for the rules.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import refexp
from refexp import RefexpError
from refexp.data.scene_file import parse_scene_text

SETTINGS = settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

floats = st.floats(allow_nan=True, allow_infinity=True, width=32) | st.sampled_from(
    [0.0, -0.0, 1e-45, 1e38, -1e38, 0.5, 1.0, 1e-8]
)
labels_text = st.text(min_size=0, max_size=6)
box_arrays = (
    hnp.arrays(
        dtype=st.sampled_from([np.float32, np.float64, np.int64, np.int8, np.uint8, np.float16]),
        shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=6),
        elements=None,
    )
    | st.lists(st.lists(floats, min_size=0, max_size=5), max_size=6)
    | st.sampled_from([None, "boxes", 3, {"a": 1}, [[None] * 4], [["1", "2", "3", "4"]]])
)
label_lists = (
    st.lists(labels_text, max_size=7)
    | st.lists(st.integers(-3, 10), max_size=7)
    | st.sampled_from([None, "cup", 5, [None], [b"cup"]])
)
targets = st.integers(-2, 8) | st.sampled_from([True, 1.5, "0", None])
formats = st.sampled_from(["xyxy", "xywh", "cxcywh", "XYWH", "", "yolo"])
sizes = st.none() | st.tuples(floats, floats) | st.sampled_from([(640,), (1, 2, 3), "640x480"])


def well_formed(e: Any, n: int) -> None:
    assert isinstance(e, refexp.Expression)
    assert 0 <= e.target < n
    assert e.text == "" or e.text.startswith("the ")
    assert e.relation is None or e.relation in refexp.RELATIONS
    assert all(r in refexp.RELATIONS for r in e.relations)
    assert e.reference is None or (0 <= e.reference < n and e.reference != e.target)
    for score in (e.presence, e.informativeness):
        assert score is None or 0.0 <= score <= 1.0
    assert isinstance(e.to_dict(), dict) and isinstance(repr(e), str)


def reached(outcomes: list[bool], at_least: float = 0.2) -> None:
    """The examples reached both branches: at least ``at_least`` of them succeeded (so that
    the well-formedness checks ran), and some failed."""
    n, ok = len(outcomes), sum(outcomes)
    assert n >= 100, n
    assert ok >= at_least * n, f"only {ok} of {n} examples reached the success branch"
    assert ok < n, "no example reached the error branch"


def call(fn: Any, *args: Any, **kwargs: Any) -> tuple[bool, Any]:
    """(True, result) or (False, message); anything but a RefexpError fails the test."""
    try:
        return True, fn(*args, **kwargs)
    except RefexpError as e:
        assert str(e), f"{type(e).__name__} without a message"
        return False, str(e)


@st.composite
def any_scene(draw: Any) -> tuple[Any, Any, Any, str, Any]:
    """Boxes, labels, a target, a box format and an image size: half of the time a valid
    scene (of `valid_scenes`), otherwise anything at all."""
    if draw(st.booleans()):
        boxes, labels, t, fmt, size = draw(valid_scenes())
        return boxes, labels, t, fmt, size
    return draw(box_arrays), draw(label_lists), draw(targets), draw(formats), draw(sizes)


def test_describe_any_input(toy_model: refexp.Model) -> None:
    outcomes: list[bool] = []

    @SETTINGS
    @given(any_scene(), st.sampled_from(["checked", "learned", "krreg"]))
    def run(scene: Any, method: str) -> None:
        boxes, labels, t, fmt, size = scene
        kw = dict(box_format=fmt, image_size=size, method=method, model=toy_model)
        ok, out = call(refexp.describe, boxes, labels, t, **kw)
        again = call(refexp.describe, boxes, labels, t, **kw)
        assert (ok, out) == again, "same input, same output"
        if ok:
            well_formed(out, len(labels))
        outcomes.append(ok)

    run()
    reached(outcomes)


def test_describe_all_any_input(toy_model: refexp.Model) -> None:
    outcomes: list[bool] = []

    @SETTINGS
    @given(any_scene(), st.floats(-1, 2) | st.just(math.nan) | st.just(0.5))
    def run(scene: Any, th: float) -> None:
        boxes, labels, _, fmt, size = scene
        kw = dict(box_format=fmt, image_size=size, model=toy_model, threshold=th)
        ok, out = call(refexp.describe_all, boxes, labels, **kw)
        if ok:
            assert len(out) == len(labels)
            for t, e in enumerate(out):
                well_formed(e, len(labels))
                assert e.target == t
        outcomes.append(ok)

    run()
    reached(outcomes)


def test_networks_any_input(toy_model: refexp.Model) -> None:
    outcomes: list[bool] = []
    valid_pairs = valid_scenes().map(lambda s: (s[0], s[0][::-1].copy(), s[3]))

    @SETTINGS
    @given(
        valid_pairs | st.tuples(box_arrays, box_arrays, formats),
        st.lists(st.integers(-1, 7), max_size=6) | st.lists(st.integers(0, 5), min_size=12),
    )
    def run(pair: Any, rels: list[int]) -> None:
        t, r, fmt = pair
        ok, p = call(toy_model.presence, t, r, box_format=fmt)
        if ok:
            assert p.ndim == 2 and p.shape[1] == 6 and np.all((p >= 0) & (p <= 1))
            assert np.allclose(p.sum(axis=1), 1.0, atol=1e-5) if len(p) else True
        outcomes.append(ok)
        n = len(t) if isinstance(t, (list, tuple)) or getattr(t, "ndim", 0) > 0 else 0
        ok, c = call(toy_model.informativeness, t, r, rels[: n or None], box_format=fmt)
        if ok:
            assert c.ndim == 1 and np.all((c >= 0) & (c <= 1))
        ok, m = call(refexp.rule_relations, t, r, box_format=fmt)
        if ok:
            assert m.dtype == bool and m.shape[1:] == (6,)

    run()
    reached(outcomes)


@SETTINGS
@given(st.text(max_size=300) | st.from_regex(r'\{"objects": \[.{0,80}\]\}', fullmatch=True))
def test_scene_file_reader_any_text(text: str) -> None:
    ok, scene = call(parse_scene_text, text)
    if ok:
        call(refexp.describe, scene.boxes, scene.labels, 0, **scene.kwargs())


# ---- invariants on valid scenes ----------------------------------------------------------


def random_scene(seed: int, n: int) -> tuple[np.ndarray, list[str]]:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 0.8, (n, 2))
    boxes = np.concatenate([xy, xy + rng.uniform(0.02, 0.2, (n, 2))], 1)
    labels = [["cup", "book", "plate"][int(k)] for k in rng.integers(0, 3, n)]
    return boxes, labels


def has_score_ties(model: refexp.Model, boxes: np.ndarray) -> bool:
    """Whether two (subject, reference, relation) triples of the scene share an exact score."""
    n = len(boxes)
    ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    t, r = np.repeat(boxes[ii], 6, 0), np.repeat(boxes[jj], 6, 0)
    c = model.informativeness(t, r, np.tile(np.arange(6), len(ii)))
    p = model.presence(boxes[ii], boxes[jj]).reshape(-1)
    return len(np.unique(c)) < len(c) or len(np.unique(p)) < len(p)


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.integers(2, 14), st.data())
def test_reordering_the_other_objects_keeps_the_answer(
    seed: int, n: int, data: st.DataObject
) -> None:
    model = refexp.Model.default()
    boxes, labels = random_scene(seed, n)
    # Exact score ties are the documented exception (the lower index wins; a saturated
    # sigmoid gives them): excluded here.
    assume(not has_score_ties(model, boxes))
    t = data.draw(st.integers(0, n - 1))
    perm = np.array(data.draw(st.permutations(range(n))))
    before = refexp.describe(boxes, labels, t, model=model)
    moved = int(np.argmax(perm == t))
    after = refexp.describe(boxes[perm], [labels[k] for k in perm], moved, model=model)
    assert after.text == before.text
    assert after.relation == before.relation and after.unique == before.unique
    if before.reference is not None:
        assert after.reference is not None and perm[after.reference] == before.reference


@SETTINGS
@given(hnp.arrays(np.int64, (5, 4), elements=st.integers(0, 64)))
def test_mirroring_swaps_left_and_right_in_the_rules(raw: np.ndarray) -> None:
    # Coordinates on a 1/64 grid, so x -> 1 - x - w is exact.
    boxes = np.concatenate([raw[:, :2], np.minimum(raw[:, :2] + raw[:, 2:], 64)], 1) / 64.0
    assume(bool(np.all(boxes[:, 2:] >= boxes[:, :2])))
    mirrored = boxes.copy()
    mirrored[:, [0, 2]] = 1.0 - boxes[:, [2, 0]]
    t, r = np.repeat(boxes, 5, 0), np.tile(boxes, (5, 1))
    mt, mr = np.repeat(mirrored, 5, 0), np.tile(mirrored, (5, 1))
    a, b = refexp.rule_relations(t, r), refexp.rule_relations(mt, mr)
    # The engine's mirror table, checked against the rules themselves.
    swap = [refexp.RELATIONS.index(k) for k in refexp.MIRRORED]
    assert np.array_equal(a[:, swap], b)
    held = [set(np.flatnonzero(row)) for row in a]
    for opposite in (("left_of", "right_of"), ("in_front_of", "behind")):
        both = {refexp.RELATIONS.index(k) for k in opposite}
        assert not any(both <= h for h in held)


def test_labels_unicode_and_whitespace(toy_model: refexp.Model) -> None:
    boxes = [[0.1, 0.1, 0.2, 0.2], [0.5, 0.5, 0.7, 0.7]]
    e = refexp.describe(boxes, ["tasse à café", "本"], 0, model=toy_model)
    assert e.target_label == "tasse à café"
    with pytest.raises(refexp.InputError, match="label"):
        refexp.describe(boxes, ["  ", "本"], 0, model=toy_model)


def test_resolve_any_input(toy_model: refexp.Model) -> None:
    outcomes: list[bool] = []
    words = st.text(max_size=60) | st.sampled_from(
        ["the cup to the left of the book", "the cup", "the Cup on the left", "the STRASSE"]
    )

    @SETTINGS
    @given(words, any_scene(), st.floats(-1, 5) | st.just(math.nan) | st.just(0.3),
           st.floats(-0.5, 1.5) | st.just(0.1))  # fmt: skip
    def run(text: str, scene: Any, sigma: float, lead: float) -> None:
        boxes, labels, _, fmt, size = scene
        for fn, kw in (
            (refexp.resolve, {"model": toy_model, "sigma": sigma, "min_lead": lead}),
            (refexp.resolve_strict, {}),
        ):
            ok, res = call(fn, text, boxes, labels, box_format=fmt, image_size=size, **kw)
            if ok:
                assert isinstance(res, refexp.Resolution)
                assert res.unclear == (res.referent is None)
                assert res.referent is None or res.referent in res.scores
                assert (res.reason is None) == (res.referent is not None)
            outcomes.append(ok)

    run()
    reached(outcomes, 0.1)


# ---- valid scenes: the answer's invariants ---------------------------------------------------


#: Labels of valid scenes: mixed case, underscores and non-ASCII (one class each per key).
VOCABULARY = ["cup", "Cup", "book", "sports_ball", "Sports Ball", "Straße", "STRASSE", "本"]


@st.composite
def valid_scenes(draw: Any) -> tuple[np.ndarray, list[str], int, str, tuple[float, float] | None]:
    """A scene every describe accepts: 1-12 boxes inside the image, in any box format and in
    pixels or normalised, labels from a small vocabulary (so classes repeat), and a target."""
    n = draw(st.integers(1, 12))
    unit = st.floats(0.0, 0.95, allow_nan=False)
    corners = []
    for _ in range(n):
        x, y = draw(unit), draw(unit)
        w = draw(st.floats(0.0, 1.0 - x, allow_nan=False))
        h = draw(st.floats(0.0, 1.0 - y, allow_nan=False))
        corners.append([x, y, x + w, y + h])
    xyxy = np.clip(np.asarray(corners, dtype=np.float64), 0.0, 1.0)
    labels = draw(st.lists(st.sampled_from(VOCABULARY), min_size=n, max_size=n))
    fmt = draw(st.sampled_from(["xyxy", "xywh", "cxcywh"]))
    size = draw(st.sampled_from([None, (640.0, 480.0)]))
    boxes = xyxy.copy()
    if fmt == "xywh":
        boxes[:, 2:] -= boxes[:, :2]
    elif fmt == "cxcywh":
        boxes = np.hstack([(xyxy[:, :2] + xyxy[:, 2:]) / 2, xyxy[:, 2:] - xyxy[:, :2]])
    if size is not None:
        boxes = boxes * [size[0], size[1], size[0], size[1]]
    return boxes, labels, draw(st.integers(0, n - 1)), fmt, size


@SETTINGS
@given(valid_scenes(), st.sampled_from(["checked", "learned", "krreg"]), st.booleans())
def test_valid_scenes_give_answers_with_their_invariants(
    scene: Any, method: str, facing: bool
) -> None:
    boxes, labels, t, fmt, size = scene
    frame = "facing" if facing else "camera"
    kw: dict[str, Any] = {"box_format": fmt, "image_size": size, "method": method}
    e = refexp.describe(boxes, labels, t, frame=frame, **kw)
    n = len(labels)
    well_formed(e, n)
    assert e.method == method and e.frame == frame
    assert e.found or method == "krreg"  # only KRREG may be silent
    shown = " ".join(labels[t].replace("_", " ").split())
    assert e.target_label == shown
    if e.found:
        assert e.text.startswith(f"the {shown}") or e.form == "position"
        if e.method != "krreg":
            # One reference per relation said; "next to" one, "between" two, else none.
            want = {"next_to": 1, "between": 2}.get(e.form, len(e.relations))
            assert len(e.references) == want, e.text
    # Same input, same output; and describe_all agrees.
    assert refexp.describe(boxes, labels, t, frame=frame, **kw) == e
    assert refexp.describe_all(boxes, labels, frame=frame, **kw)[t] == e
    # A unique class is said by its type (checked), and what checked marks unique the strict
    # listener (in the same frame) resolves to the target.
    if method == "checked":
        key = refexp.label_key(labels[t])
        if [refexp.label_key(v) for v in labels].count(key) == 1:
            assert (e.form, e.unique) == ("type", True)
        if e.unique:
            heard = refexp.resolve_strict(
                e, boxes, labels, frame=frame, box_format=fmt, image_size=size
            )
            assert heard.referent == t, e.text


# Numbers as a detector's or a user's Python code gives them, and the ones numpy converts with
# care: past float32's range (numpy warns of the overflow), ints float32 cannot hold exactly,
# bools and numpy scalars (read by numpy), -0.0 and the smallest subnormal.
plain_numbers = (
    st.floats(0.0, 1.0)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.integers(-(2**26), 2**26)
    | st.sampled_from([True, False, np.float64(0.25), np.float32(0.5), 2**24, 2**24 + 1])
    | st.sampled_from([-(2**24) - 1, 2**70, 3.4028235e38, 3.4028236e38, 1e39, -1e39, 5e-324])
    | st.sampled_from([-0.0, 0.1, 1 / 3])
)
box_rows = st.lists(plain_numbers, min_size=3, max_size=5).flatmap(
    lambda r: st.sampled_from([r, tuple(r)])
)
plain_boxes = st.lists(
    st.lists(st.floats(0.0, 0.45), min_size=2, max_size=2).map(
        lambda xy: [xy[0], xy[1], xy[0] + 0.5, xy[1] + 0.25]
    )
    | box_rows,
    min_size=1,
    max_size=5,
).flatmap(lambda b: st.sampled_from([b, tuple(b)]))


def outcome(call: Any) -> tuple[Any, ...]:
    """What a call gives: its result, or its error's type and message; and the messages of its
    warnings."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            got: tuple[Any, ...] = ("ok", call())
        except RefexpError as e:
            got = ("error", type(e), str(e))
    return (*got, frozenset(str(w.message) for w in caught))


@SETTINGS
@given(plain_boxes)
def test_boxes_as_lists_are_read_as_numpy_reads_them(toy_model: refexp.Model, boxes: Any) -> None:
    # Lists and tuples of plain numbers are read without numpy: every value must be the float32
    # numpy makes of it, with the warning numpy gives (of an overflow), and what numpy refuses
    # must be refused.
    labels = ["cup"] * len(boxes)
    for call in (
        lambda b: toy_model.presence(b, b).tobytes(),
        lambda b: refexp.describe(b, labels, 0, model=toy_model, method="learned"),
    ):
        got = outcome(lambda call=call: call(boxes))
        try:
            converted = outcome(lambda: np.asarray(boxes, dtype=np.float32))
        except (ValueError, TypeError):
            assert got[0] == "error", (boxes, got)
            continue
        # The warnings numpy gives converting the boxes (once per conversion: `presence`
        # converts them twice), then the call's own.
        want = outcome(lambda call=call, arr=converted[1]: call(arr))
        assert got == (*want[:-1], converted[-1] | want[-1]), boxes


@SETTINGS
@given(
    st.lists(plain_numbers, min_size=1, max_size=4).flatmap(
        lambda d: st.sampled_from([d, tuple(d)])
    )
)
def test_depth_as_a_list_is_read_as_numpy_reads_it(toy_model: refexp.Model, depth: Any) -> None:
    # As the boxes: each depth the float32 numpy makes of it, numpy's warnings and refusals
    # kept. The boxes overlap left to right, so that depth orders them (in front of, behind).
    boxes = [[0.3 + 0.01 * k, 0.1 + 0.2 * k, 0.2, 0.15] for k in range(len(depth))]
    labels = ["cup"] * len(depth)

    def call(d: Any) -> Any:
        return refexp.describe_all(boxes, labels, box_format="xywh", depth=d, model=toy_model)

    got = outcome(lambda: call(depth))
    try:
        converted = outcome(lambda: np.asarray(depth, dtype=np.float32))
    except (ValueError, TypeError):
        assert got[0] == "error", (depth, got)
        return
    want = outcome(lambda: call(converted[1]))
    assert got == (*want[:-1], converted[-1] | want[-1]), depth
