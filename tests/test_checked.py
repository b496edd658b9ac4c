"""The checked speaker (`method="checked"`, the default): its forms, its promise (every
expression marked unique resolves to its target under both listeners with the speaking
model: a round-trip property over random valid scenes), and that it always speaks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import refexp
from refexp.listen import DEFAULT_MARGIN, parse

SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@st.composite
def scenes(draw: st.DrawFn) -> tuple[np.ndarray, list[str]]:
    """Valid scenes of 2-12 objects of a few classes (so most objects are ambiguous)."""
    n = draw(st.integers(2, 12))
    vocab = ["cup", "book", "wine glass", "plate"][: draw(st.integers(1, 4))]
    labels = [draw(st.sampled_from(vocab)) for _ in range(n)]
    unit = st.floats(0.0, 1.0, allow_nan=False, width=32)
    boxes = []
    for _ in range(n):
        x, y = draw(unit) * 0.9, draw(unit) * 0.9
        w = 0.02 + draw(unit) * (0.98 - x) * 0.5
        h = 0.02 + draw(unit) * (0.98 - y) * 0.5
        boxes.append([x, y, w, h])
    return np.asarray(boxes, dtype=np.float32), labels


FORMS = ("type", "relation", "relations", "position", "next_to", "between", "to_you")
#: Every combination of the options that change the words.
VIEWS = [
    {"frame": f, "personal": p, "view": v}
    for f in ("camera", "facing")
    for p in (False, True)
    for v in ("image", "table")
]


@SETTINGS
@given(scenes(), st.sampled_from(VIEWS), st.booleans(), st.data())
def test_unique_words_resolve_to_their_target(
    toy_model: refexp.Model,
    scene: tuple[np.ndarray, list[str]],
    view: dict[str, object],
    with_depth: bool,
    data: st.DataObject,
) -> None:
    boxes, labels = scene
    kw: dict[str, object] = {"box_format": "xywh", **view}
    if with_depth:
        metres = st.floats(0.5, 5.0, allow_nan=False, width=32)
        kw["depth"] = data.draw(st.lists(metres, min_size=len(labels), max_size=len(labels)))
    for model in (refexp.Model.default(), toy_model):
        said = refexp.describe_all(boxes, labels, model=model, **kw)
        for t, e in enumerate(said):
            assert e.method == "checked" and e.found and e.text.startswith("the ")
            assert e.form in FORMS
            assert e.lead is not None and -1.0 <= e.lead <= 1.0
            assert e == refexp.describe(boxes, labels, t, model=model, **kw)
            assert parse(e, labels).form == e.form, e.text
            if not e.unique:
                continue
            assert e.lead > refexp.DEFAULT_MIN_LEAD
            soft = refexp.resolve(e, boxes, labels, model=model, **kw)
            strict = refexp.resolve_strict(e, boxes, labels, **kw)
            assert soft.referent == t, (e.text, soft)
            assert strict.referent == t, (e.text, strict)
            # The same words as a string, as the robot says them.
            again = refexp.resolve(e.text, boxes, labels, model=model, said_by="robot", **kw)
            assert again.referent == t


# Three cups in a row on a table; a book right of the middle one, a plate far below.
#                  x     y     w     h
ROW = np.array(
    [
        [0.05, 0.30, 0.08, 0.10],  # 0 cup
        [0.40, 0.30, 0.08, 0.10],  # 1 cup
        [0.80, 0.30, 0.08, 0.10],  # 2 cup
        [0.52, 0.28, 0.12, 0.15],  # 3 book
        [0.00, 0.80, 1.00, 0.15],  # 4 plate
    ],
    dtype=np.float32,
)
ROW_LABELS = ["cup", "cup", "cup", "book", "plate"]


def test_every_form_parses_and_resolves() -> None:
    kw = {"box_format": "xywh"}
    assert parse("the cup on the left").position == ("left", 0)
    assert parse("the second cup from the right").position == ("right", 1)
    assert parse("the third wine glass from the top", ["wine glass"]).target_label == "wine glass"
    two = parse("the cup to the left of the book and behind the plate", ROW_LABELS).phrase
    assert two.form == "relations" and [
        (q.relations, q.references[0].label) for q in two.qualifiers
    ] == [(("left_of",), "book"), (("behind",), "plate")]
    krreg = parse("the cup behind and to the left of the book").phrase
    assert krreg.form == "relations" and krreg.qualifiers[0].relations == ("behind", "left_of")
    # "at the bottom" alone is a position; "at the bottom of the plate" a relation.
    assert parse("the cup at the bottom").form == "position"
    assert parse("the cup at the bottom of the plate").form == "relation"
    assert parse("the cup next to the book", ROW_LABELS).form == "next_to"
    assert parse("the cup between the book and the plate", ROW_LABELS).form == "between"
    assert parse("the cup nearest to you", ROW_LABELS).form == "to_you"
    # Unfinished words are still read: what is there is understood, nothing raises.
    assert parse("the cup on the left of", ROW_LABELS).form == "position"
    assert parse("the cup to the left of the book and", ROW_LABELS).form == "relation"
    assert not parse("the", ROW_LABELS).heard_object
    # Positions under both listeners.
    for words, want in (
        ("the cup on the left", 0),
        ("the second cup from the left", 1),
        ("the cup on the right", 2),
        ("the second cup from the right", 1),
    ):
        assert refexp.resolve(words, ROW, ROW_LABELS, **kw).referent == want, words
        assert refexp.resolve_strict(words, ROW, ROW_LABELS, **kw).referent == want, words
    # The three cups are level: no "cup at the top"; and no fourth cup.
    assert refexp.resolve_strict("the cup at the top", ROW, ROW_LABELS, **kw).unclear
    assert refexp.resolve("the fourth cup from the left", ROW, ROW_LABELS, **kw).unclear
    # Two clauses: both must hold (strict); the middle cup is the one left of the book.
    r = refexp.resolve_strict(
        "the cup to the left of the book and behind the plate", ROW, ROW_LABELS, **kw
    )
    assert r.referent is None  # cup 0 is left of the book and behind the plate too
    r = refexp.resolve("the cup to the left of the book", ROW, ROW_LABELS, **kw)
    assert r.referent == 1 and 0 < r.lead <= 1


def test_the_checked_speaker_on_a_row_of_cups() -> None:
    said = refexp.describe_all(ROW, ROW_LABELS, box_format="xywh")
    assert [e.form for e in said][3:] == ["type", "type"]
    assert said[3].text == "the book" and said[3].unique and said[3].lead == 1.0
    for t in range(3):
        e = said[t]
        assert e.unique, e.text
        assert refexp.resolve(e, ROW, ROW_LABELS, box_format="xywh").referent == t
    d = said[0].to_dict()
    assert d["form"] == said[0].form and d["lead"] == pytest.approx(said[0].lead)


def test_nothing_distinguishes_identical_objects_but_it_still_speaks() -> None:
    boxes = np.array([[0.2, 0.2, 0.1, 0.1], [0.2, 0.2, 0.1, 0.1], [0.6, 0.6, 0.1, 0.1]], np.float32)
    for t in (0, 1):
        e = refexp.describe(boxes, ["cup", "cup", "book"], t, box_format="xywh")
        assert e.found and " cup" in e.text and not e.unique
        assert e.lead is not None and e.lead <= refexp.DEFAULT_MIN_LEAD


def test_check_settings_are_validated_and_used() -> None:
    with pytest.raises(refexp.InputError, match="min_lead"):
        refexp.describe(ROW, ROW_LABELS, 0, box_format="xywh", min_lead=1.5)
    with pytest.raises(refexp.InputError, match="sigma"):
        refexp.describe(ROW, ROW_LABELS, 0, box_format="xywh", sigma=0.0)
    # A stricter check: whatever is marked unique wins by more than the margin asked.
    for margin in (0.0, 0.5, 0.9, 0.999):
        for t in range(3):
            e = refexp.describe(ROW, ROW_LABELS, t, box_format="xywh", min_lead=margin)
            assert e.found and (not e.unique or e.lead > margin), (margin, e)
    assert DEFAULT_MARGIN <= refexp.DEFAULT_MIN_LEAD
