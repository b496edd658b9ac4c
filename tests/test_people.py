"""The listener on what people say (`refexp.resolve`, `clarify`): one test per phrase kind with
the exact answer, the README's table of phrasings, the grammar page's completeness, and that
no text raises."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import refexp

REPO = Path(__file__).resolve().parents[1]

# The README's scene: 0 cup, 1 banana (left), 2 banana (right), 3 apple, 4 bottle, 5 scissors.
BOXES = [[437, 110, 527, 205], [9, 241, 123, 399], [500, 272, 592, 430],
         [142, 266, 218, 333], [75, 5, 183, 218], [261, 159, 422, 217]]  # fmt: skip
LABELS = ["cup", "banana", "banana", "apple", "bottle", "scissors"]
KW: dict[str, Any] = {"image_size": (640, 576)}


def heard(words: Any, **kw: Any) -> refexp.Resolution:
    return refexp.resolve(words, BOXES, LABELS, **KW, **kw)


@pytest.mark.parametrize(
    ("words", "referent", "form"),
    [
        # The phrase inside an utterance; case, punctuation, fillers and colours.
        ("please give me the banana on the left", 1, "position"),
        ("Could you hand me the YELLOW banana next to the scissors?", 2, "next_to"),
        ("that cup", 0, "type"),
        ("cup", 0, "type"),
        ("the one on the left", 1, "position"),
        # Positions.
        ("the left banana", 1, "position"),
        ("left banana", 1, "position"),
        ("the rightmost banana", 2, "position"),
        ("the banana on the far right", 2, "position"),
        ("the second banana from the left", 2, "position"),
        ("the 2nd banana from the right", 1, "position"),
        ("the last banana on the right", 2, "position"),
        ("the big banana", 1, "position"),
        # The six relations in their wordings.
        ("the banana left of the apple", 1, "relation"),
        ("the banana to the left of the apple", 1, "relation"),
        ("the banana left to the apple", 1, "relation"),
        ("the banana under the cup", 2, "relation"),
        ("the banana beneath the cup", 2, "relation"),
        ("the banana to the right of the scissors", 2, "relation"),
        # Beyond the six.
        ("the banana near the apple", 1, "next_to"),
        ("the banana beside the apple", 1, "next_to"),
        ("the banana closest to the apple", 1, "next_to"),
        ("the banana far from the apple", 2, "far_from"),
        ("the banana nearest to you", 2, "to_you"),
        # A nested reference: the reference's own qualifier first.
        ("the cup to the right of the left banana", 0, "relation"),
    ],
)
def test_what_people_say_is_resolved(words: str, referent: int, form: str) -> None:
    r = heard(words)
    assert (r.referent, r.form, r.reason) == (referent, form, None), r


def test_what_was_understood_is_structured() -> None:
    r = heard("could you hand me the yellow banana next to the scissors please?")
    assert r.understood is not None and r.understood.label == "banana"
    (q,) = r.understood.qualifiers
    assert q.kind == "nearest" and q.references[0].label == "scissors"
    assert r.ignored == ("yellow",) and r.said == "the banana next to the scissors"
    nested = heard("the cup right of the banana on the left").understood
    assert nested is not None
    ref = nested.qualifiers[0].references[0]
    assert nested.qualifiers[0].relations == ("right_of",) and ref.position == ("left", 0)


@pytest.mark.parametrize(
    ("words", "reason", "question"),
    [
        ("the bananas", "ambiguous", "Do you mean the left banana or the right banana?"),
        ("Banana", "ambiguous", "Do you mean the left banana or the right banana?"),
        ("the middle banana", "nothing fits",
         "I don't see a middle banana. Do you mean the left banana or the right banana?"),
        ("the banana behind the bottle", "nothing fits",
         "I don't see a banana behind the bottle. Do you mean the left banana or the right "
         "banana?"),
        ("the banana between the apple and the cup", "nothing fits",
         "I don't see a banana between the apple and the cup. Do you mean the left banana or "
         "the right banana?"),
        ("the mug", "not seen", "I don't see a mug. Which object do you mean?"),
        ("the cupz", "not seen", "I don't see a cupz. Do you mean the cup?"),
        ("the banana next to the mug", "not seen",
         "I don't see a mug. Do you mean the left banana or the right banana?"),
        ("hello robot", "no object",
         "Which object do you mean? I see a cup, a banana, an apple, a bottle and scissors."),
    ],
)  # fmt: skip
def test_unclear_words_get_a_reason_and_a_question(words: str, reason: str, question: str) -> None:
    c = refexp.clarify(words, BOXES, LABELS, **KW)
    assert c.resolution.referent is None and c.resolution.reason == reason
    assert c.question == question
    for i, e in zip(c.candidates, c.expressions):
        assert e.target == i and heard(e).referent == i


def test_the_suggestion_and_the_missing_class() -> None:
    r = heard("the cupz")
    assert (r.missing, r.suggestion) == ("cupz", "cup")
    assert heard("the mug").suggestion is None


def test_the_listeners_own_body_and_frames() -> None:
    # Facing the camera, the person's left is the image's right; "your left" is the robot's.
    assert heard("the left banana", frame="facing").referent == 2
    assert heard("the banana on my left", frame="facing").referent == 2
    assert heard("the banana on your left", frame="facing").referent == 1
    # "nearest to me": the person beside the camera, or across the table when facing.
    assert heard("the banana nearest to me").referent == 2
    assert heard("the banana nearest to me", frame="facing").referent == 1
    # With depth, depth decides.
    assert heard("the banana nearest to you", depth=[1, 0.5, 2.0, 1, 1, 1]).referent == 1
    # The table view: up in the image is the back.
    assert heard("the banana at the back", view="table").referent in (1, 2)
    assert heard("the banana in front of the cup", view="table").referent == 2


def test_a_scene_resolves_as_the_function_does() -> None:
    scene = refexp.Scene(BOXES, LABELS, **KW)
    for words in ("the left banana", "the bananas", "the mug", ""):
        assert scene.resolve(words) == heard(words)
        assert scene.resolve_strict(words) == refexp.resolve_strict(words, BOXES, LABELS, **KW)


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(max_size=600), st.binary(max_size=600)))
def test_no_text_raises(words: str | bytes) -> None:
    text = words if isinstance(words, str) else words.decode("utf-8", errors="replace")
    for r in (heard(words), refexp.resolve_strict(words, BOXES, LABELS, **KW)):
        assert (r.referent is None) == (r.reason is not None)
        assert r.truncated == (len(text) > refexp.MAX_UTTERANCE_CHARS)
    c = refexp.clarify(words, BOXES, LABELS, **KW)
    assert (c.question is None) == (c.resolution.referent is not None)


def test_huge_and_odd_text_is_answered() -> None:
    r = heard("the left banana " + "very " * 10_000)
    assert r.truncated and r.referent == 1
    assert heard("\x00\xff\ud7ff 香蕉").reason in ("no object", "not seen")
    assert heard(b"the left banana\xff").referent == 1
    with pytest.raises(refexp.InputError, match="words must be"):
        refexp.Scene(BOXES, LABELS, **KW)._core.resolve(None, 5, refexp.Options(), None)


def answer_cell(words: str) -> str:
    """The README table's answer for ``words``."""
    c = refexp.clarify(words, BOXES, LABELS, **KW)
    r = c.resolution
    if r.referent is not None:
        said = refexp.describe(BOXES, LABELS, r.referent, **KW).text
        return f"object {r.referent} ({said})"
    return f"unclear, *{r.reason}*: {c.question}"


def test_the_readme_table_of_phrasings_is_what_the_listener_answers() -> None:
    text = (REPO / "README.md").read_text()
    block = text.split("<!-- phrasings -->", 1)[1].split("\n\n", 1)[0]
    rows = [line for line in block.splitlines() if line.startswith('| "')]
    assert len(rows) >= 12
    for row in rows:
        words = row.split('"')[1]
        assert row == f'| "{words}" | {answer_cell(words)} |', row


def test_the_grammar_page_lists_every_wording() -> None:
    page = (REPO / "docs" / "grammar.md").read_text()
    plain = re.sub(r"\s+", " ", page)
    for kind, words in refexp._refexp.lexicon().items():
        for w in words:
            if kind == "fillers":
                assert re.search(rf"\b{re.escape(w)}\b", plain), w
            else:
                assert f"`{w}`" in plain, (kind, w)


def test_the_listen_benchmark_meets_its_targets(tmp_path: Path) -> None:
    import json
    import subprocess
    import sys

    from conftest import need_shared

    data = need_shared("data", "vrd")
    out = tmp_path / "listen.json"
    subprocess.run(
        [sys.executable, str(REPO / "benches/listen.py"), "--data", str(data), "--repeats",
         "200", "--json", str(out)],
        check=True, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    report = json.loads(out.read_text())
    groups = report["groups"]
    assert groups["unambiguous"]["correct"] >= 97.0
    assert groups["ambiguous"]["correct"] >= 95.0 and groups["no fit"]["correct"] >= 95.0
    assert report["exceptions"] == 0
    np.testing.assert_array_less(0, [g["cases"] for g in groups.values()])
    # The documented table is this run's (the phrasings are seeded).
    sys.path.insert(0, str(REPO / "benches"))
    try:
        import listen as bench
    finally:
        sys.path.pop(0)
    doc = (REPO / "docs" / "evaluation.md").read_text().split("<!-- listen-table -->")[1]
    rows = [line for line in bench.markdown(report).splitlines() if line.startswith("| ")]
    assert rows and all(row in doc for row in rows), "docs/evaluation.md's listen table differs"
