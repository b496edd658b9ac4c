"""The robot loop: the facing frame, measured depth, the stateful Speaker, clarify, replay."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import refexp
from refexp.cli import main

REPO = Path(__file__).resolve().parents[1]
SWAP = {
    "left_of": "right_of",
    "right_of": "left_of",
    "in_front_of": "behind",
    "behind": "in_front_of",
}
SIDE = {
    "left": "right",
    "right": "left",
    "top": "top",
    "bottom": "bottom",
    "small": "small",
    "big": "big",
}


def random_scene(seed: int) -> tuple[np.ndarray, list[str]]:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 9))
    xy = rng.random((n, 2)) * 0.8
    wh = 0.03 + rng.random((n, 2)) * 0.15
    labels = [["cup", "book", "plate"][int(rng.integers(0, 3))] for _ in range(n)]
    return np.hstack([xy, xy + wh]).astype(np.float32), labels


# ---- frame ----------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["checked", "learned", "krreg"])
def test_the_facing_frame_mirrors_both_axes_exactly(method: str) -> None:
    for seed in range(40):
        boxes, labels = random_scene(seed)
        cam = refexp.describe_all(boxes, labels, method=method)
        face = refexp.describe_all(boxes, labels, method=method, frame="facing")
        for c, f in zip(cam, face):
            assert f.frame == "facing" and c.frame == "camera"
            assert f.relations == tuple(SWAP.get(r, r) for r in c.relations)
            assert (f.references, f.form, f.unique, f.found) == (
                c.references,
                c.form,
                c.unique,
                c.found,
            )
            if c.position is not None:
                assert f.position == (SIDE[c.position[0]], c.position[1])
            # The words heard in the facing frame mean the same object.
            if c.found and c.unique:
                heard = refexp.resolve_strict(f.text, boxes, labels, frame="facing")
                assert heard.referent == refexp.resolve_strict(c.text, boxes, labels).referent


def test_personal_positions_say_your_and_are_understood() -> None:
    boxes = [[0.05, 0.4, 0.15, 0.5], [0.45, 0.4, 0.55, 0.5], [0.85, 0.4, 0.95, 0.5]]
    labels = ["cup"] * 3
    e = refexp.describe(boxes, labels, 0, frame="facing", personal=True)
    assert e.text == "the cup on your right"
    assert refexp.resolve(e, boxes, labels, frame="facing").referent == 0
    assert refexp.describe(boxes, labels, 0, personal=True).text == "the cup on your left"
    with pytest.raises(refexp.InputError, match="frame must be"):
        refexp.describe(boxes, labels, 0, frame="listener")


# ---- depth ----------------------------------------------------------------------------------

# Two cups in line with a book: cup 0 is lower in the image (the 2D proxy: in front of the
# book) but 0.6 m farther than it; cup 1 is higher in the image but nearer.
DEPTH_BOXES = [
    [0.40, 0.70, 0.50, 0.85],
    [0.42, 0.10, 0.52, 0.25],
    [0.35, 0.35, 0.60, 0.60],
]
DEPTH_LABELS = ["cup", "cup", "book"]
DEPTH = [1.6, 0.6, 1.0]


def test_depth_overrides_the_image_y_proxy() -> None:
    b, lab = DEPTH_BOXES, DEPTH_LABELS
    assert refexp.resolve_strict("the cup in front of the book", b, lab).referent == 0
    assert refexp.resolve_strict("the cup in front of the book", b, lab, depth=DEPTH).referent == 1
    assert refexp.resolve_strict("the cup behind the book", b, lab, depth=DEPTH).referent == 0
    # The soft listener's RPN is replaced too: presence 1 or 0 by the depth rule.
    assert refexp.resolve("the cup behind the book", b, lab, depth=DEPTH).referent == 0
    # The speakers say what depth says: cup 0 at the back (behind the book), cup 1 at the
    # front; without depth the image puts cup 0 at the bottom.
    for method, words in (
        ("checked", ["the back cup", "the front cup"]),
        ("krreg", ["the cup behind the book", "the cup in front of the book"]),
    ):
        said = [refexp.describe(b, lab, t, depth=DEPTH, method=method) for t in (0, 1)]
        assert [e.text for e in said] == words, method
        for t, e in enumerate(said):
            assert e.unique and refexp.resolve_strict(e, b, lab, depth=DEPTH).referent == t
    assert refexp.describe(b, lab, 0).text == "the bottom cup"
    for t, wrong in ((0, "in_front_of"), (1, "behind")):
        assert wrong not in refexp.describe(b, lab, t, depth=DEPTH, method="learned").relations
    # Without depth nothing changes.
    assert refexp.describe(b, lab, 0) == refexp.describe(b, lab, 0, depth=None)


def test_depth_needs_lateral_overlap() -> None:
    # Far apart side by side, 1 m apart in depth: neither is in front of the other.
    b = [[0.05, 0.4, 0.15, 0.5], [0.8, 0.4, 0.9, 0.5]]
    rule = refexp.resolve_strict("the cup behind the book", b, ["cup", "book"], depth=[2.0, 1.0])
    assert rule.unclear


@pytest.mark.parametrize(
    ("depth", "message"),
    [
        ([1.0, float("nan"), 1.0], "depth 1"),
        ([1.0, -0.5, 1.0], "depth 1"),
        ([0.0, 1.0, 1.0], "depth 0"),
        ([1.0, 1.0], "3 boxes but 2 depths"),
        ([[1.0, 1.0, 1.0]], "shape"),
        ("far", "depth must"),
    ],
)
def test_bad_depth_is_an_input_error(depth: object, message: str) -> None:
    for call in (
        lambda: refexp.describe(DEPTH_BOXES, DEPTH_LABELS, 0, depth=depth),
        lambda: refexp.resolve("the cup", DEPTH_BOXES, DEPTH_LABELS, depth=depth),
        lambda: refexp.Speaker().describe(DEPTH_BOXES, DEPTH_LABELS, 0, depth=depth),
    ):
        with pytest.raises(refexp.InputError, match=message):
            call()


# ---- the Speaker ----------------------------------------------------------------------------

TABLE = np.array(
    [
        [0.10, 0.40, 0.20, 0.55],  # 0 cup, left of the book
        [0.70, 0.40, 0.80, 0.55],  # 1 cup, right of the book
        [0.35, 0.35, 0.60, 0.60],  # 2 book
        [0.10, 0.75, 0.90, 0.95],  # 3 plate
    ],
    dtype=np.float32,
)
TABLE_LABELS = ["cup", "cup", "book", "plate"]


def jittered(seed: int, frames: int, level: float = 0.02) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    size = np.repeat(TABLE[:, 2:] - TABLE[:, :2], 2, axis=1)
    return [
        np.clip(TABLE + rng.normal(0, level, TABLE.shape) * size, 0, 1).astype(np.float32)
        for _ in range(frames)
    ]


def test_the_speaker_keeps_its_words_under_jitter() -> None:
    for target in (0, 1):
        speaker = refexp.Speaker()
        said = [speaker.describe(b, TABLE_LABELS, target) for b in jittered(target, 60)]
        assert said[0].continuity == "new" and said[0].kept is False
        assert all(e.continuity == "kept" and e.kept for e in said[1:])
        assert len({e.text for e in said}) == 1
        # Each frame's words still find the target.
        assert refexp.resolve(said[-1], jittered(9, 1)[0], TABLE_LABELS).referent == target
    assert refexp.describe(TABLE, TABLE_LABELS, 0).continuity is None
    assert refexp.describe(TABLE, TABLE_LABELS, 0).kept is None


def test_words_that_become_wrong_are_replaced() -> None:
    ids = [0, 1, 2, 3]
    speaker = refexp.Speaker()
    first = speaker.describe(TABLE, TABLE_LABELS, 0, track_ids=ids)
    # The other cup (the same track) moves to the far left: "the left cup" now points the
    # listener at it.
    assert first.text == "the left cup"
    moved = TABLE.copy()
    moved[1] = [0.00, 0.40, 0.08, 0.55]
    assert refexp.resolve(first.text, moved, TABLE_LABELS, min_lead=0.1).referent != 0
    again = speaker.describe(moved, TABLE_LABELS, 0, track_ids=ids)
    assert again.continuity == "replaced" and again.text != first.text
    assert again.text == refexp.describe(moved, TABLE_LABELS, 0).text
    assert refexp.resolve(again, moved, TABLE_LABELS).referent == 0


def test_a_much_better_expression_wins_after_switch_after_frames() -> None:
    # Four cups in a row: the second from the left. Then it is lifted above the others:
    # "the cup at the top" is shorter; it takes over after switch_after frames.
    cups = np.array(
        [
            [0.1, 0.4, 0.18, 0.5],
            [0.3, 0.4, 0.38, 0.5],
            [0.5, 0.4, 0.58, 0.5],
            [0.7, 0.4, 0.78, 0.5],
        ],
        dtype=np.float32,
    )
    labels, ids = ["cup"] * 4, [0, 1, 2, 3]
    speaker = refexp.Speaker(switch_after=3)
    e = speaker.describe(cups, labels, 1, track_ids=ids, frame_id="0")
    assert (e.text, e.continuity) == ("the second cup from the left", "new")
    up = cups.copy()
    up[1] = [0.3, 0.1, 0.38, 0.2]
    fresh = refexp.describe(up, labels, 1)
    assert fresh.text == "the cup at the top"
    seen = [speaker.describe(up, labels, 1, track_ids=ids, frame_id=str(k)) for k in range(1, 5)]
    assert [s.continuity for s in seen[:2]] == ["kept", "kept"]
    assert seen[0].text == e.text
    assert seen[2].continuity == "improved" and seen[2].text == fresh.text
    assert seen[3].continuity == "kept" and seen[3].text == fresh.text


# Two overlapping cups that no position tells apart; the plate does.
GROUNDED = np.array(
    [
        [0.60, 0.53, 0.76, 0.73],  # 0 cup
        [0.63, 0.61, 0.82, 0.80],  # 1 cup
        [0.05, 0.20, 0.16, 0.33],  # 2 book
        [0.74, 0.43, 0.80, 0.49],  # 3 plate
    ],
    dtype=np.float32,
)


def test_a_missed_reference_is_remembered() -> None:
    speaker = refexp.Speaker(memory=3)
    first = speaker.describe(GROUNDED, TABLE_LABELS, 0)
    assert first.text == "the cup to the left of the plate"
    ref = first.reference
    assert ref == 3
    keep = [i for i in range(4) if i != ref]
    missed = speaker.describe(GROUNDED[keep], [TABLE_LABELS[i] for i in keep], 0)
    assert missed.text == first.text and missed.kept
    # The remembered object follows the frame's own objects.
    assert missed.reference == 3
    assert len(speaker.track_ids) == 4
    speaker.reset()
    assert speaker.track_ids == []


def test_the_same_frame_twice_does_not_advance_the_tracks() -> None:
    speaker = refexp.Speaker(memory=0)
    speaker.describe(TABLE, TABLE_LABELS, 0)
    ids = speaker.track_ids
    for t in range(4):
        speaker.describe(TABLE, TABLE_LABELS, t)
    assert speaker.track_ids == ids


def test_iou_association_follows_moving_objects() -> None:
    speaker = refexp.Speaker()
    speaker.describe(TABLE, TABLE_LABELS, 0)
    ids = speaker.track_ids
    # Shuffled order, slightly moved: the ids follow the objects, not the indices.
    order = [2, 0, 3, 1]
    moved = TABLE[order] + 0.01
    speaker.describe(moved, [TABLE_LABELS[i] for i in order], 1)
    assert speaker.track_ids == [ids[i] for i in order]


def test_speaker_errors_and_options() -> None:
    s = refexp.Speaker()
    with pytest.raises(refexp.InputError, match="one id per object"):
        s.describe(TABLE, TABLE_LABELS, 0, track_ids=[1, 2])
    with pytest.raises(refexp.InputError, match="twice"):
        s.describe(TABLE, TABLE_LABELS, 0, track_ids=[1, 1, 2, 3])
    with pytest.raises(refexp.InputError, match="integers"):
        s.describe(TABLE, TABLE_LABELS, 0, track_ids=[1.5, 2, 3, 4])
    with pytest.raises(refexp.InputError, match="out of range"):
        s.describe(TABLE, TABLE_LABELS, 7)
    with pytest.raises(refexp.InputError, match="unknown argument 'colour'"):
        s.describe(TABLE, TABLE_LABELS, 0, colour="red")
    with pytest.raises(refexp.InputError, match="hold_lead"):
        refexp.Speaker(hold_lead=1.5)
    with pytest.raises(refexp.InputError, match="switch_after"):
        refexp.Speaker(switch_after=0)
    facing = s.describe(TABLE, TABLE_LABELS, 0, frame="facing")
    assert facing.frame == "facing"


def test_speaker_expressions_pickle_with_their_continuity() -> None:
    e = refexp.Speaker().describe(TABLE, TABLE_LABELS, 0, frame="facing")
    back = pickle.loads(pickle.dumps(e))
    assert back == e and back.continuity == "new" and back.frame == "facing"
    assert hash(back) == hash(e)
    assert e.to_dict()["continuity"] == "new"


def test_one_speaker_shared_by_threads_stays_consistent() -> None:
    # Four threads, one target each, on the same stream of frames (track ids given): the
    # shared state must stay whole whatever the interleaving.
    speaker = refexp.Speaker()
    frames = jittered(3, 40)
    ids = [10, 11, 12, 13]
    results: dict[int, list[tuple[int, refexp.Expression]]] = {t: [] for t in range(4)}
    errors: list[BaseException] = []

    def work(t: int) -> None:
        try:
            for k, b in enumerate(frames):
                results[t].append((k, speaker.describe(b, TABLE_LABELS, t, track_ids=ids)))
        except BaseException as ex:
            errors.append(ex)

    threads = [threading.Thread(target=work, args=(t,)) for t in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for t, said in results.items():
        assert len(said) == len(frames)
        # Each track is new once: its held words were never lost or mixed with another's.
        assert [e.continuity for _, e in said].count("new") == 1, t
        assert said[0][1].continuity == "new"
        for k, e in said:
            assert e.target == t and e.target_label == TABLE_LABELS[t]
            if e.unique and e.form != "type":
                assert refexp.resolve_strict(e, frames[k], TABLE_LABELS).referent == t, e
    assert speaker.track_ids == ids


# ---- clarify --------------------------------------------------------------------------------


def test_clarify_names_each_candidate_unambiguously() -> None:
    c = refexp.clarify("the cup", TABLE, TABLE_LABELS)
    assert c.question is not None and c.question.startswith("Do you mean ")
    assert sorted(c.candidates) == [0, 1]
    for i, e in zip(c.candidates, c.expressions):
        assert e.text in c.question and e.target == i and e.unique
        assert refexp.resolve(e, TABLE, TABLE_LABELS).referent == i
    assert c.question.endswith("?") and " or " in c.question


def test_clarify_asks_nothing_when_the_words_are_clear_and_says_what_is_missing() -> None:
    e = refexp.describe(TABLE, TABLE_LABELS, 1)
    c = refexp.clarify(e.text, TABLE, TABLE_LABELS)
    assert c.question is None and c.candidates == (1,)
    absent = refexp.clarify("the apple", TABLE, TABLE_LABELS)
    assert absent.candidates == () and "don't see an apple" in (absent.question or "")
    facing = refexp.clarify("the cup", TABLE, TABLE_LABELS, frame="facing")
    assert all(x.frame == "facing" for x in facing.expressions)


# ---- CLI ------------------------------------------------------------------------------------


def test_cli_clarify(capsys: pytest.CaptureFixture[str]) -> None:
    scene = str(REPO / "examples/ambiguous_scene.json")
    assert main(["clarify", scene, "the banana"]) == 1
    out = capsys.readouterr().out
    assert out == "Do you mean the left banana or the right banana?\n"
    assert main(["clarify", scene, "the banana on the left", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["question"] is None and doc["candidates"] == [1]


def test_cli_replay_on_the_shipped_stream() -> None:
    stream = REPO / "examples/stream.jsonl"
    r = subprocess.run(
        [sys.executable, "-m", "refexp", "replay", str(stream), "--target-track", "2", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert len(rows) == len(stream.read_text().splitlines()) == 60
    seen = [row for row in rows if row["text"]]
    assert seen[0]["continuity"] == "new"
    assert sum(row["changed"] for row in seen) <= 2
    assert any(row["continuity"] == "not in view" for row in rows)


def test_cli_replay_reports_a_frame_without_track_ids(tmp_path: Path) -> None:
    bad = tmp_path / "s.jsonl"
    bad.write_text(json.dumps({"objects": [{"label": "cup", "box": [0.1, 0.1, 0.2, 0.2]}]}))
    assert main(["replay", str(bad), "--target-track", "0"]) == 2


def test_cli_describe_facing(capsys: pytest.CaptureFixture[str]) -> None:
    scene = str(REPO / "examples/ambiguous_scene.json")
    assert main(["describe", scene, "--target", "2", "--frame", "facing"]) == 0
    # The right banana in the image is on the left of a person facing the camera.
    assert capsys.readouterr().out.strip() == "the left banana"


# ---- the stream benchmark -------------------------------------------------------------------


def test_the_stream_benchmark_meets_its_targets_and_matches_the_docs(tmp_path: Path) -> None:
    from conftest import need_module, need_shared

    data = need_shared("data", "vrd")
    authors = need_shared("models", "dogan2019")
    need_module("h5py")
    out = tmp_path / "stream.json"
    subprocess.run(
        [sys.executable, str(REPO / "benches/stream.py"), "--data", str(data),
         "--authors", str(authors), "--json", str(out)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    rows = json.loads(out.read_text())["rows"]
    speaker, stateless = rows["speaker (IoU)"], rows["stateless"]
    assert speaker["changes_per_100_stable"] <= 2.0
    assert speaker["correct"] >= stateless["correct"]
    # The documented table is this run's (the cost column is a timing, not compared here).
    lines = (REPO / "docs" / "robot-loop.md").read_text().splitlines()
    at = lines.index("<!-- stream-table -->")
    for line in lines[at + 3 : at + 6]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        got = rows[cells[0]]
        assert cells[1:4] == [
            f"{got['changes_per_100_stable']:.2f}",
            f"{got['changes_per_100_entering_leaving']:.2f}",
            f"{got['correct']:.1f}",
        ], cells[0]
