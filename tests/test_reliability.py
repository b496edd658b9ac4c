"""Nothing lost, nothing unbounded, nothing silently wrong: one test per finding of the close
review and the new user's trial (each fails on the code before the fix)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import refexp
from refexp.data.sources import iter_scenes

from conftest import need_module, need_shared

REPO = Path(__file__).resolve().parents[1]


def cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "refexp", *args],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, **(env or {})},
    )


# ---- wrong answers without an error ---------------------------------------------------------


def test_labels_that_differ_in_case_are_one_class_said_as_the_user_spells_them() -> None:
    boxes = [[0.05, 0.4, 0.15, 0.5], [0.70, 0.4, 0.80, 0.5], [0.40, 0.35, 0.55, 0.55]]
    e = refexp.describe(boxes, ["Cup", "cup", "book"], 0)
    assert e.text == "the left Cup" and e.unique, e
    assert e.target_label == "Cup"
    assert refexp.resolve(e, boxes, ["Cup", "cup", "book"]).referent == 0
    assert refexp.resolve_strict(e.text, boxes, ["Cup", "cup", "book"]).referent == 0
    # Unicode case folding: "Straße" and "STRASSE" are one class; so are "Çay" and "çay".
    assert refexp.label_key("Straße") == refexp.label_key("STRASSE") == "strasse"
    assert refexp.label_key(" Çay_Bardağı ") == refexp.label_key("çay bardağı")
    rng = np.random.default_rng(7)
    vocab = ["Cup", "cup", "CUP", "book", "Straße", "STRASSE", "çay", "Çay"]
    checked = 0
    for _ in range(60):
        n = int(rng.integers(3, 7))
        xy = rng.random((n, 2)) * 0.8
        b = np.hstack([xy, xy + 0.05 + rng.random((n, 2)) * 0.12]).astype(np.float32)
        labels = [vocab[int(rng.integers(0, len(vocab)))] for _ in range(n)]
        for e in refexp.describe_all(b, labels):
            if e.unique:
                checked += 1
                assert e.target_label == " ".join(labels[e.target].split())
                assert refexp.resolve_strict(e, b, labels).referent == e.target, (labels, e)
    assert checked > 100


#: Three cups in front of and below a laptop: none is behind it.
NOTHING_BEHIND = (
    [[0.44, 0.50, 0.54, 0.62], [0.53, 0.76, 0.63, 0.88], [0.52, 0.82, 0.62, 0.94],
     [0.40, 0.30, 0.60, 0.55]],
    ["cup", "cup", "cup", "laptop"],
)  # fmt: skip


def test_words_that_nothing_fits_pick_no_object_and_clarify_says_so() -> None:
    boxes, labels = NOTHING_BEHIND
    # "behind" hardly holds for any cup: presence below MIN_FIT everywhere. Scored anyway
    # (P x proximity), cup 0 would win by a wide lead: 0.023 / 0.003 / 0.002.
    p = refexp.Model.default().presence(boxes[:3], [boxes[3]] * 3)[:, 5]
    assert p.max() < refexp.MIN_FIT
    c = np.array([[(b[0] + b[2]) / 2, (b[1] + b[3]) / 2] for b in boxes])
    raw = {i: float(p[i] * np.exp(-np.linalg.norm(c[i] - c[3]) / 0.3)) for i in range(3)}
    assert refexp.listen.decide(raw, 0.1).referent == 0
    r = refexp.resolve("the cup behind the laptop", boxes, labels)
    assert r.referent is None and r.unclear and r.reason == "nothing fits"
    assert set(r.scores.values()) == {0.0}
    c = refexp.clarify("the cup behind the laptop", boxes, labels)
    assert c.question is not None
    assert c.question.startswith("I don't see a cup behind the laptop. Do you mean ")
    assert sorted(c.candidates) == [0, 1, 2]
    for i, e in zip(c.candidates, c.expressions):
        assert e.text in c.question and e.target == i


TABLE = np.array(
    [[0.10, 0.40, 0.20, 0.55], [0.75, 0.40, 0.85, 0.55], [0.40, 0.35, 0.60, 0.60]], np.float32
)
TABLE_LABELS = ["cup", "cup", "laptop"]


def test_held_words_that_became_ambiguous_are_replaced_in_that_frame() -> None:
    s = refexp.Speaker()
    first = s.describe(TABLE, TABLE_LABELS, 0, track_ids=[1, 2, 3])
    assert first.unique and refexp.resolve_strict(first, TABLE, TABLE_LABELS).referent == 0
    # A new cup enters below the target, as far left as it: "the left cup" is now unclear.
    now = np.vstack([TABLE, [[0.105, 0.65, 0.205, 0.80]]])
    labels = [*TABLE_LABELS, "cup"]
    for frame in range(4):
        e = s.describe(now, labels, 0, track_ids=[1, 2, 3, 4])
        assert e.text != first.text or not e.unique, (frame, e)
        if e.unique:
            assert refexp.resolve_strict(e, now, labels).referent == 0, e
    assert refexp.resolve_strict(first.text, now, labels).unclear


def test_a_still_scene_forgets_an_object_that_left_it() -> None:
    s = refexp.Speaker(memory=5)
    s.describe(TABLE, TABLE_LABELS, 0, track_ids=[1, 2, 3])
    assert s.track_ids == [1, 2, 3]
    gone = TABLE[:2]
    for _ in range(6):  # the same two boxes, frame after frame
        e = s.describe(gone, TABLE_LABELS[:2], 0, track_ids=[1, 2])
    assert s.track_ids == [1, 2], "the laptop is still remembered after 6 frames"
    assert "laptop" not in e.text
    # A repeated frame (same frame_id) does not age the tracks; a different input under the
    # same frame_id is refused.
    s2 = refexp.Speaker(memory=1)
    s2.describe(TABLE, TABLE_LABELS, 0, track_ids=[1, 2, 3], frame_id=1)
    s2.describe(gone, TABLE_LABELS[:2], 0, track_ids=[1, 2], frame_id=2)
    for _ in range(3):
        s2.describe(gone, TABLE_LABELS[:2], 1, track_ids=[1, 2], frame_id=2)
    assert s2.track_ids == [1, 2, 3]
    with pytest.raises(refexp.InputError, match="frame_id"):
        s2.describe(TABLE, TABLE_LABELS, 0, track_ids=[1, 2, 3], frame_id=2)


def test_a_remembered_target_is_named_by_its_track() -> None:
    s = refexp.Speaker()
    s.describe(TABLE, TABLE_LABELS, 0, track_ids=[1, 2, 3])
    # The target (track 1) is missed in this frame: it is remembered, and can be described.
    e = s.describe(TABLE[1:], TABLE_LABELS[1:], target_track=1, track_ids=[2, 3])
    assert e.target == 2 and s.track_ids[e.target] == 1 and e.found and e.target_label == "cup"
    with pytest.raises(refexp.InputError, match="target_track 9"):
        s.describe(TABLE[1:], TABLE_LABELS[1:], target_track=9, track_ids=[2, 3])
    with pytest.raises(refexp.InputError, match="not both"):
        s.describe(TABLE, TABLE_LABELS, 0, target_track=1, track_ids=[1, 2, 3])


def test_unchanged_words_of_the_learned_method_are_kept() -> None:
    r = cli("replay", str(REPO / "examples/stream.jsonl"), "--target-track", "2", "--method",
            "learned", "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    seen = [row for row in rows if row["text"]]
    assert len(seen) > 40
    for row in seen[1:]:
        if not row["changed"]:
            assert row["continuity"] == "kept", row


def coco(path: Path, **extra: Any) -> Path:
    doc = {
        "images": [{"id": 1, "file_name": "a.jpg", "width": 640, "height": 480}],
        "annotations": [
            {"id": 10, "image_id": 1, "category_id": 47, "bbox": [10, 20, 50, 60]},
            {"id": 11, "image_id": 1, "category_id": 47, "bbox": [400, 20, 50, 60]},
            {"id": 13, "image_id": 1, "category_id": 1, "bbox": [0, 0, 640, 480], "iscrowd": 1},
        ],
        "categories": [{"id": 1, "name": "person"}, {"id": 47, "name": "cup"}],
    }
    doc.update(extra)
    path.write_text(json.dumps(doc))
    return path


def test_one_coco_reader_with_one_rule(tmp_path: Path) -> None:
    f = coco(tmp_path / "c.json")
    dets = refexp.detect.from_coco(f)
    (scene,) = iter_scenes(f, "coco")
    assert dets.labels == [o["label"] for o in scene["objects"]] == ["cup", "cup"]
    assert np.allclose(dets.boxes[:, :2], [o["box"][:2] for o in scene["objects"]])
    assert refexp.detect.from_coco(json.loads(f.read_text())).labels == ["cup", "cup"]


def test_substitutions_are_errors_that_name_the_line_or_the_category(tmp_path: Path) -> None:
    # A COCO category missing from 'categories' is not said as its number.
    bad = json.loads(coco(tmp_path / "c.json").read_text())
    bad["annotations"][0]["category_id"] = 99
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    for read in (lambda: list(iter_scenes(tmp_path / "bad.json", "coco")),
                 lambda: refexp.detect.from_coco(tmp_path / "bad.json")):  # fmt: skip
        with pytest.raises(refexp.InputError, match=r"annotation 10 .*category_id 99"):
            read()
    # An Open Images class missing from --classes is an error naming the line.
    boxes = tmp_path / "boxes.csv"
    boxes.write_text("ImageID,LabelName,XMin,XMax,YMin,YMax\na,/m/cup,0.1,0.2,0.1,0.3\n"
                     "a,/m/odd,0.5,0.6,0.1,0.3\n")  # fmt: skip
    (tmp_path / "classes.csv").write_text("/m/cup,cup\n")
    with pytest.raises(refexp.InputError, match=r"boxes.csv:3: class '/m/odd'"):
        list(iter_scenes(boxes, "openimages", classes=tmp_path / "classes.csv"))
    # A line that is not UTF-8 is a bad scene with its line number, not a replaced one.
    good = json.dumps(
        {
            "id": "a",
            "objects": [
                {"label": "cup", "box": [0.1, 0.1, 0.2, 0.2]},
                {"label": "cup", "box": [0.5, 0.1, 0.6, 0.2]},
            ],
        }
    )
    lines = tmp_path / "s.jsonl"
    lines.write_bytes(good.encode() + b"\n" + good.replace("cup", "c\xffp").encode("latin-1")
                      + b"\n" + good.encode() + b"\n")  # fmt: skip
    s = refexp.annotate(lines, tmp_path / "o.jsonl")
    assert s.scenes == 3 and s.errors == 1 and s.rows == 4
    (err,) = [json.loads(x) for x in (tmp_path / "o.jsonl/_errors.jsonl").read_text().splitlines()]
    assert err["line"] == 2 and "not UTF-8" in err["error"]
    assert "\ufffd" not in (tmp_path / "o.jsonl/part-00000.jsonl").read_text()


def test_one_object_detected_under_two_classes_is_described_once() -> None:
    need_module("onnxruntime")
    need_module("PIL")
    photo = need_shared("data", "images", "tabletop_many.jpg")
    model = need_shared("models", "centernet-mobilenetv3-coco80.onnx")
    from refexp.detect import detect
    from refexp.detect.types import OVERLAP_IOU

    raw = detect(photo, str(model), keep_overlaps=True)
    assert "fork" in raw.labels and "spoon" in raw.labels  # the detector's twin rows
    dets = detect(photo, str(model))
    from refexp._convert import ious

    for i in range(len(dets)):
        others = [k for k in range(len(dets)) if k != i]
        assert ious(dets.boxes[others], dets.boxes[i]).max() <= OVERLAP_IOU
    assert len(dets) == len(raw) - 1 and dets.labels.count("spoon") < raw.labels.count("spoon")


def test_tags_of_a_picture_never_hide_each_other() -> None:
    from refexp.research.draw import tag_places

    boxes = np.array([[100, 100, 200, 200], [100, 100, 205, 190], [102, 98, 150, 150]], float)
    places = tag_places(boxes, [(60.0, 14.0)] * 3, [0, 1, 2], (640.0, 480.0))
    rects = list(places.values())
    for a in range(3):
        for b in range(a + 1, 3):
            r, q = rects[a], rects[b]
            assert r[2] <= q[0] or q[2] <= r[0] or r[3] <= q[1] or q[3] <= r[1], (r, q)


def test_expression_equality_is_on_fields_that_to_dict_shows() -> None:
    b = [[0.05, 0.4, 0.15, 0.5], [0.45, 0.4, 0.55, 0.5], [0.85, 0.4, 0.95, 0.5]]
    plain = refexp.describe(b, ["cup"] * 3, 0)
    mine = refexp.describe(b, ["cup"] * 3, 0, personal=True)
    assert plain != mine and plain.to_dict() != mine.to_dict()
    assert mine.to_dict()["personal"] is True and plain.to_dict()["personal"] is False
    assert mine.personal


# ---- data mixed or lost ---------------------------------------------------------------------


def scene_set(path: Path, n: int = 10) -> Path:
    rows = []
    for k in range(n):
        objs = [{"label": "cup", "box": [0.1 + 0.01 * k, 0.1, 0.2, 0.2]},
                {"label": "cup", "box": [0.6, 0.1, 0.7, 0.2]},
                {"label": "book", "box": [0.35, 0.1, 0.5, 0.3]}]  # fmt: skip
        rows.append(json.dumps({"id": f"s{k}", "objects": objs}))
    path.write_text("\n".join(rows) + "\n")
    return path


def test_resume_refuses_a_run_with_other_settings_and_names_them(tmp_path: Path) -> None:
    src, out = scene_set(tmp_path / "s.jsonl"), tmp_path / "o.jsonl"
    refexp.annotate(src, out, chunk_size=4)
    (out / "part-00002.jsonl").unlink()  # an interrupted run
    with pytest.raises(refexp.InputError, match=r"chunk_size: 4 then, 3 now"):
        refexp.annotate(src, out, chunk_size=3, resume=True)
    with pytest.raises(refexp.InputError, match=r'options.method: "checked" then, "learned" now'):
        refexp.annotate(src, out, chunk_size=4, resume=True, method="learned")
    s = refexp.annotate(src, out, chunk_size=4, resume=True)
    assert (s.chunks, s.skipped_chunks, s.scenes) == (1, 2, 10)
    # A fresh run with another chunk size leaves no part of the old one behind.
    s = refexp.annotate(src, out, chunk_size=5)
    assert sorted(p.name for p in out.glob("part-*")) == ["part-00000.jsonl", "part-00001.jsonl"]
    assert json.loads((out / "_summary.json").read_text())["scenes"] == 10
    rows = [json.loads(x) for p in sorted(out.glob("part-*")) for x in p.read_text().splitlines()]
    assert len(rows) == 20 and len({(r["scene_id"], r["object"]) for r in rows}) == 20
    run = json.loads((out / "_run.json").read_text())
    assert run["chunk_size"] == 5 and run["refexp"] == refexp.__version__
    # An edited input is a different run too.
    src.write_text(src.read_text() + src.read_text().splitlines()[0] + "\n")
    with pytest.raises(refexp.InputError, match="inputs"):
        refexp.annotate(src, out, chunk_size=5, resume=True)
    with pytest.raises(refexp.InputError, match="chunk_size must be an integer"):
        refexp.annotate(src, out, chunk_size="10")  # type: ignore[arg-type]


def test_an_unreachable_ray_cluster_fails_within_the_timeout(tmp_path: Path) -> None:
    need_module("ray")
    src = scene_set(tmp_path / "s.jsonl", 2)
    code = (
        "import refexp, sys\n"
        "try:\n"
        f"    refexp.annotate({str(src)!r}, {str(tmp_path / 'o.jsonl')!r}, ray='127.0.0.1:9',"
        " ray_timeout=3)\n"
        "except refexp.InputError as e:\n"
        "    print(e); sys.exit(3)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, r.stderr
    assert "cannot reach the Ray cluster at '127.0.0.1:9' within 3 s" in r.stdout


def test_rows_join_back_to_their_source(tmp_path: Path) -> None:
    f = coco(tmp_path / "c.json")
    lines = tmp_path / "c.jsonl"
    refexp.data.sources.write_scenes(iter_scenes(f, "coco"), lines)
    refexp.annotate(lines, tmp_path / "o.jsonl")
    rows = [json.loads(x) for x in (tmp_path / "o.jsonl/part-00000.jsonl").read_text().splitlines()]
    assert [(r["scene_id"], r["image"], r["image_size"], r["object_id"]) for r in rows] == [
        ("1", "a.jpg", [640.0, 480.0], "10"),
        ("1", "a.jpg", [640.0, 480.0], "11"),
    ]
    need_module("pyarrow")
    import pyarrow.parquet as pq

    refexp.annotate(lines, tmp_path / "o.parquet")
    t = pq.read_table(tmp_path / "o.parquet").to_pylist()
    assert [(r["image"], r["object_id"], r["image_size"]) for r in t] == [
        ("a.jpg", "10", [640.0, 480.0]),
        ("a.jpg", "11", [640.0, 480.0]),
    ]


# ---- unbounded memory and time ----------------------------------------------------------------


def test_a_huge_one_class_scene_is_refused_at_once_in_bounded_memory() -> None:
    code = (
        "import numpy as np, refexp\n"
        "rng = np.random.default_rng(0); xy = rng.random((10000, 2)) * 0.9\n"
        "b = np.hstack([xy, xy + 0.01]).astype(np.float32)\n"
        "for call in (lambda: refexp.describe(b, ['cup'] * 10000, 0),\n"
        "             lambda: refexp.describe_all(b, ['cup'] * 10000)):\n"
        "    try:\n"
        "        call(); print('no error')\n"
        "    except refexp.InputError as e:\n"
        "        print(e)\n"
        # The peak of this process's own memory (ru_maxrss would include the parent's at fork).
        "hwm = [v for v in open('/proc/self/status') if v.startswith('VmHWM')][0]\n"
        "print(int(hwm.split()[1]) // 1024)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    first, second, rss = r.stdout.splitlines()
    assert "needs 99990000 box pairs" in first and "MAX_PAIRS" in first
    assert "describing all 10000 objects" in second
    assert int(rss) < 300, rss
    # Within the budget, a one-class scene is described.
    rng = np.random.default_rng(0)
    xy = rng.random((500, 2)) * 0.9
    b = np.hstack([xy, xy + 0.02]).astype(np.float32)
    assert refexp.describe(b, ["cup"] * 500, 0).found


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the module's ELF headers")
def test_the_compiled_modules_static_tls_leaves_room_for_the_libraries_after_it() -> None:
    # Every thread-local of the compiled module is static TLS (its allocator's model), whose
    # room (about 1.6 KB in glibc) is shared with every library a process loads after it:
    # libgomp (torch), or a second copy of the module. 656 bytes of it failed the second copy
    # beside numpy; the engine's per-thread memory is boxed, so only pointers are there.
    import struct

    from refexp import _refexp

    data = Path(_refexp.__file__).read_bytes()
    assert data[:5] == b"\x7fELF\x02", "a 64-bit ELF module"
    phoff, phentsize, phnum = (
        struct.unpack_from("<Q", data, 0x20)[0],
        *struct.unpack_from("<HH", data, 0x36),
    )
    tls = [
        struct.unpack_from("<Q", data, phoff + k * phentsize + 0x28)[0]
        for k in range(phnum)
        if struct.unpack_from("<I", data, phoff + k * phentsize)[0] == 7  # PT_TLS
    ]
    assert len(tls) == 1 and tls[0] <= 256, tls


def test_reads_are_bounded_and_name_the_file_and_the_line(tmp_path: Path) -> None:
    fifo = tmp_path / "scene.json"
    os.mkfifo(fifo)  # opening it for reading would block forever
    with pytest.raises(refexp.SceneFileError, match="not a regular file"):
        refexp.data.scene_file.load_scene(fifo)
    big = tmp_path / "big.json"
    with big.open("wb") as f:
        f.truncate(refexp.data.scene_file.MAX_SCENE_BYTES + 1)
    with pytest.raises(refexp.SceneFileError, match="at most 16777216 are read"):
        refexp.data.scene_file.load_scene(big)
    stream = tmp_path / "s.jsonl"
    frame = json.dumps({"objects": [{"label": "cup", "box": [0.1, 0.1, 0.2, 0.2], "track": 1}]})
    with stream.open("w") as f:
        f.write(frame + "\n" + " " * (refexp.data.scene_file.MAX_SCENE_BYTES + 10) + "x\n")
    r = cli("replay", str(stream), "--target-track", "1")
    assert r.returncode == 2 and f"{stream}:2: the line has more than" in r.stderr
    s = refexp.annotate(stream, tmp_path / "o.jsonl", targets="all")
    assert s.errors == 2  # no id on line 1; line 2 too long
    errs = (tmp_path / "o.jsonl/_errors.jsonl").read_text().splitlines()
    assert "more than 16777216 bytes" in json.loads(errs[1])["error"]


@pytest.mark.filterwarnings("ignore::refexp.LearnedMethodWarning")
def test_a_busy_speaker_does_not_hold_the_gil() -> None:
    # The paper's method on a one-class scene of 1,200 objects: calls of a few tenths of a
    # second, each holding the speaker's lock.
    speaker = refexp.Speaker(method="learned")
    rng = np.random.default_rng(0)
    xy = rng.random((1200, 2)) * 0.9
    big = np.hstack([xy, xy + 0.02]).astype(np.float32)
    labels = ["cup"] * 1200
    done, stop = threading.Event(), threading.Event()

    def busy() -> None:
        # Calls one after another, each holding the speaker's lock while it works, until this
        # thread has been watched long enough (however fast a call is).
        while not stop.is_set():
            speaker.describe(big, labels, 0)
        done.set()

    def waiting() -> None:
        while not done.is_set():
            assert isinstance(speaker.track_ids, list)  # waits for the busy call's lock
            speaker.reset()

    threads = [threading.Thread(target=busy), threading.Thread(target=waiting)]
    for t in threads:
        t.start()
    gaps, start = [], time.perf_counter()
    last = start
    while not done.is_set():
        now = time.perf_counter()
        gaps.append(now - last)
        last = now
        if (now - start > 0.5 and len(gaps) >= 100) or now - start > 10:
            stop.set()
        time.sleep(0.001)
    for t in threads:
        t.join()
    # This thread sleeps 1 ms at a time. A wait for the lock that held the GIL would stall it
    # for a whole call (0.35 s and more, measured with such a build), again and again.
    assert len(gaps) >= 100 and max(gaps) < 0.25, max(gaps)
    stalled = sum(g for g in gaps if g > 0.004) / sum(gaps)
    assert stalled < 0.2, stalled


# ---- errors that name what was wrong ----------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: refexp.describe([[0, 0, 0.1, 0.1]], ["cup"], 0, sigma="a"), "sigma"),
        (lambda: refexp.describe([[0, 0, 0.1, 0.1]], ["cup"], 0, personal=1), "personal"),
        (lambda: refexp.describe([[0, 0, 0.1, 0.1]], ["cup"], 0, threshold="x"), "threshold"),
        (lambda: refexp.Speaker(switch_after=2.5), "switch_after"),
        (lambda: refexp.Speaker(memory=2**40), "memory"),
        (lambda: refexp.Speaker(hold_lead="a"), "hold_lead"),
        (lambda: refexp.Model.from_bytes("abc"), "data"),
        (lambda: refexp.annotate("x.jsonl", "o.jsonl", chunk_size="10"), "chunk_size"),
        (lambda: refexp.Options(frame=3), "frame"),
        (lambda: refexp.Options(min_lead=1.0), "min_lead"),
        (lambda: refexp.Options().replace(colour="red"), "colour"),
    ],
)  # fmt: skip
def test_every_bad_option_names_its_argument(call: Any, name: str) -> None:
    with pytest.raises(refexp.InputError) as e:
        call()
    assert name in str(e.value)


def test_a_bad_setting_is_refused_after_an_equal_good_one() -> None:
    # Settings made once are remembered; 1 == True and 1.0 == 1 must not let a bad one through.
    boxes = np.array([[0, 0, 0.2, 0.2], [0.5, 0.5, 0.7, 0.7]], dtype=np.float32)
    scene = refexp.Scene(boxes, ["cup", "cup"])
    for good, bad in (({"personal": True}, {"personal": 1}), ({"sigma": 1}, {"sigma": True})):
        refexp.describe(boxes, ["cup", "cup"], 0, **good)
        scene.describe(0, **good)
        for call in (
            lambda bad=bad: refexp.describe(boxes, ["cup", "cup"], 0, **bad),
            lambda bad=bad: scene.describe(0, **bad),
        ):
            with pytest.raises(refexp.InputError) as e:
                call()
            assert next(iter(bad)) in str(e.value)


def test_the_command_line_gives_one_line_and_a_non_zero_exit(tmp_path: Path) -> None:
    scene = str(REPO / "examples/ambiguous_scene.json")
    r = cli("draw", scene, "-t", "2", "--out", str(tmp_path))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "is a folder" in r.stderr
    r = cli("draw", scene, "-t", "2", "--out", "/no/such/dir/x.png")
    assert r.returncode == 2 and "does not exist" in r.stderr
    assert not Path("/no/such/dir").exists()
    r = cli("detect", scene, "--score", "1.5")
    assert r.returncode == 2 and "in [0, 1]" in r.stderr
    r = cli("describe", scene, "--point", "540,350")  # --point alone picks the object
    assert r.returncode == 0 and r.stdout == "the right banana\n", r.stderr
    r = cli("describe", str(REPO / "examples"), "-t", "0")
    assert r.returncode == 2 and "is a folder" in r.stderr
    r = cli("replay", str(REPO / "examples/stream.jsonl"), "--target-track", "99")
    assert r.returncode == 2 and "track 99" in r.stderr and r.stderr.count("\n") == 1
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"refexp {refexp.__version__}"
    # A reader that goes away: no traceback.
    p = subprocess.Popen(
        [sys.executable, "-m", "refexp", "replay", str(REPO / "examples/stream.jsonl"),
         "--target-track", "2", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    assert p.stdout is not None and p.stderr is not None
    p.stdout.readline()
    p.stdout.close()
    err = p.stderr.read().decode()
    p.wait(timeout=60)
    assert "Traceback" not in err and "BrokenPipe" not in err


def test_an_offline_maskrcnn_is_one_line(tmp_path: Path) -> None:
    need_module("torchvision")
    photo = need_shared("data", "images", "ambiguous_scene.jpg")
    # An empty torch cache: the weights must be fetched, and nothing can be reached.
    env = {"TORCH_HOME": str(tmp_path), "https_proxy": "http://127.0.0.1:9",
           "HTTPS_PROXY": "http://127.0.0.1:9"}  # fmt: skip
    r = cli("describe", str(photo), "--detector", "maskrcnn", "-t", "0", env=env)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "cannot fetch torchvision's Mask R-CNN weights" in r.stderr
