"""The listeners (`refexp.resolve`, `resolve_strict`) and the evaluation benchmark, on
hand-built scenes with known answers, and `refexp eval` on the real VRD test split."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

import refexp
from refexp import InputError
from refexp.listen import parse
from refexp.research.evaluate import (
    BenchScene,
    Said,
    Table,
    benchmark_scenes,
    bootstrap_interval,
    evaluate,
    markdown_report,
)

from conftest import need_module, need_shared

# Two cups left of a book, one near it and one far; a plate below everything.
#            x     y     w     h      (normalised xywh)
SCENE = np.array(
    [
        [0.05, 0.30, 0.08, 0.10],  # 0 cup, far left
        [0.40, 0.30, 0.08, 0.10],  # 1 cup, just left of the book
        [0.55, 0.28, 0.15, 0.15],  # 2 book
        [0.00, 0.70, 1.00, 0.25],  # 3 plate (wide, below)
    ],
    dtype=np.float32,
)
LABELS = ["cup", "cup", "book", "plate"]


def test_parse_strings_and_expressions() -> None:
    assert parse("The cup to the left of the book.") == parse("the cup to the left of the book")
    p = parse("the cup behind and to the left of the sports ball", ["cup", "sports_ball"])
    assert p.relations == ("behind", "left_of") and p.reference_label == "sports ball"
    assert parse("the wine glass behind the cup", ["wine", "wine_glass", "cup"]).target_label == (
        "wine glass"
    )
    assert parse("the cup").relations == ()
    e = refexp.describe(SCENE, LABELS, 1, box_format="xywh")
    assert parse(e).target_label == "cup" and parse(e).relations == e.relations
    # What people say, with the parts the speaker never says.
    assert parse("a cup", LABELS).form == "type"
    assert parse("the cup beside the book", LABELS).form == "next_to"
    assert parse("the cup to the left of", LABELS).position == ("left", 0)
    # Without labels, each unknown single word is taken as a noun.
    assert parse("the mug next to the laptop").reference_label == "laptop"


def test_soft_listener_prefers_the_nearer_fit_and_knows_ties() -> None:
    kw = {"box_format": "xywh"}
    # Both cups are left of the book; the near one fits better.
    r = refexp.resolve("the cup to the left of the book", SCENE, LABELS, **kw)
    assert r.referent == 1 and not r.unclear and r.scores[1] > r.scores[0] > 0
    # Without the distance (huge sigma) the two are close: unclear at a wide margin.
    r = refexp.resolve(
        "the cup to the left of the book", SCENE, LABELS, sigma=1e6, min_lead=0.5, **kw
    )
    assert r.unclear and r.referent is None
    # Two cups with one box: a tie, whatever is said.
    dup = np.vstack([SCENE[[1, 1]], SCENE[2:]])
    assert refexp.resolve("the cup to the left of the book", dup, LABELS, **kw).unclear
    # A bare expression is clear only for a unique class.
    assert refexp.resolve("the book", SCENE, LABELS, **kw).referent == 2
    assert refexp.resolve("the cup", SCENE, LABELS, **kw).unclear
    # An unknown reference class: nothing fits.
    assert refexp.resolve("the cup behind the dog", SCENE, LABELS, **kw).unclear
    with pytest.raises(InputError, match="sigma"):
        refexp.resolve("the cup", SCENE, LABELS, sigma=0, **kw)


def test_strict_listener_follows_the_rules() -> None:
    kw = {"box_format": "xywh"}
    # Both cups are left of the book by the rule: unclear.
    assert refexp.resolve_strict("the cup to the left of the book", SCENE, LABELS, **kw).unclear
    # Move cup 0 to the right of the book: now only cup 1 fits.
    moved = SCENE.copy()
    moved[0, 0] = 0.85
    r = refexp.resolve_strict("the cup to the left of the book", moved, LABELS, **kw)
    assert r.referent == 1 and not r.unclear
    assert (
        refexp.resolve_strict("the cup to the right of the book", moved, LABELS, **kw).referent == 0
    )
    # Both relations must hold: cup 1 is left of the book but not below it.
    assert refexp.resolve_strict(
        "the cup in front of and to the left of the book", moved, LABELS, **kw
    ).unclear


def fixed(answers: dict[int, Said | None]) -> object:
    def run(scene: BenchScene, targets: Sequence[int]) -> dict[int, Said | None]:
        return {t: answers.get(t) for t in targets}

    return run


def said(t: int, rel: str, ref: int) -> Said:
    phrase = refexp.PHRASES[refexp.RELATIONS.index(rel)]
    return Said(
        t, LABELS[t], (rel,), ref, LABELS[ref], f"the {LABELS[t]} {phrase} the {LABELS[ref]}"
    )


def other_model() -> refexp.Model:
    """The bundled model with RPN's last bias nudged: other weights, so an outside judge."""
    m = refexp.Model.default()
    rpn = m.layers("rpn")
    w, b, act = rpn[-1]
    rpn[-1] = (w, b + np.float32(0.01), act)
    return refexp.Model.from_layers(rpn, m.layers("rin"), {"source": "nudged"})


def test_evaluate_counts_outcomes_naturalness_and_mirroring() -> None:
    scene = BenchScene("s", SCENE, LABELS, frozenset({(1, 2, refexp.RELATIONS.index("left_of"))}))
    assert scene.targets() == [0, 1]
    speaker, judge = refexp.Model.default(), other_model()
    tables = [
        Table(
            "t",
            speaker,
            judge,
            {
                # cup 1 "left of the book": soft-correct; cup 0 said nothing.
                "a": fixed({1: said(1, "left_of", 2)}),
                # Both cups described by the book on their left... which is wrong for both.
                "b": fixed({0: said(0, "right_of", 2), 1: said(1, "right_of", 2)}),
            },
        )
    ]
    rows: list[dict[str, object]] = []
    report = evaluate([scene], tables, dump=rows.append, resamples=200)  # type: ignore[arg-type]
    assert report["scenes"] == 1 and report["targets"] == 2
    t = report["tables"]["t"]
    assert t["speaker"]["hash"] == speaker.content_hash != t["judge"]["hash"]
    assert t["self_judged"] is False
    a, b = t["methods"]["a"], t["methods"]["b"]
    assert a["soft"]["correct"] == 50.0 and a["soft"]["none"] == 50.0
    assert a["strict"]["unclear"] == 50.0  # both cups are left of the book by the rule
    assert b["strict"]["correct"] == 0.0 and b["strict"]["unclear"] == 100.0  # no cup fits
    # One scene: every resample is that scene, so the interval is the point.
    assert a["soft_correct_ci95"] == pytest.approx((50.0, 50.0))
    # Naturalness: target 1 is annotated "left of the book", which method a said.
    assert a["naturalness"] == {
        "targets_with_annotations": 1,
        "exact_match": 100.0,
        "class_match": 100.0,
    }
    assert b["naturalness"]["exact_match"] == 0.0
    # A fixed answer does not follow the mirror: left stays left, so it counts as changed.
    assert a["mirror_changed"] == 50.0  # the silent target stays silent in the mirror
    assert {r["target"] for r in rows} == {0, 1} and rows[1]["t/a"]["soft"] == "correct"


def test_a_table_refuses_a_judge_with_the_speakers_weights() -> None:
    m = refexp.Model.default()
    same = refexp.Model.from_bytes(m.to_bytes({"source": "a renamed copy"}))
    assert same.content_hash == m.content_hash  # metadata does not enter the hash
    assert other_model().content_hash != m.content_hash
    with pytest.raises(InputError, match="its own words"):
        Table("t", m, same, {})
    t = Table("t", m, same, {}, allow_self_judge=True)
    assert t.self_judged


def test_bootstrap_interval_is_seeded_and_covers_the_estimate() -> None:
    rng = np.random.default_rng(1)
    totals = rng.integers(1, 8, size=300)
    hits = rng.binomial(totals, 0.6)
    lo, hi = bootstrap_interval(hits, totals, seed=3)
    assert (lo, hi) == bootstrap_interval(hits, totals, seed=3)
    point = 100 * hits.sum() / totals.sum()
    assert lo < point < hi and 2 < hi - lo < 15


def test_benchmark_scenes_merge_near_duplicates() -> None:
    from types import SimpleNamespace

    image = SimpleNamespace(
        name="x",
        boxes=np.array(
            [[0.1, 0.1, 0.2, 0.2], [0.1, 0.1, 0.2, 0.201], [0.5, 0.5, 0.1, 0.1]], np.float32
        ),
        labels=["cup", "cup", "book"],
        relations={(1, 2, 0), (0, 2, 0)},
    )
    (scene,) = benchmark_scenes([image])
    assert scene.labels == ["cup", "book"] and scene.relations == frozenset({(0, 1, 0)})
    assert scene.targets() == []


def run_eval(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "refexp", "eval", *args],
        capture_output=True,
        text=True,
        timeout=900,
    )


def test_eval_cli_on_the_vrd_test_split(tmp_path: Path) -> None:
    data = need_shared("data", "vrd")
    authors = need_shared("models", "dogan2019")
    need_module("h5py")
    out, chart, dump = tmp_path / "r.json", tmp_path / "r.png", tmp_path / "d.jsonl"
    r = run_eval(
        "--data", str(data), "--authors", str(authors), "--limit", "120", "--bootstrap", "200",
        "--json", str(out), "--plot", str(chart), "--dump", str(dump),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "targets (objects sharing their class)" in r.stdout
    assert "SELF-JUDGED" not in r.stdout
    report = json.loads(out.read_text())
    assert set(report["tables"]) == {"bundled", "authors"}
    bundled, theirs = report["tables"]["bundled"], report["tables"]["authors"]
    # Each table: one speaker, an outside judge; the two models judge each other.
    assert bundled["speaker"]["hash"] != bundled["judge"]["hash"]
    assert bundled["judge"]["hash"] == theirs["speaker"]["hash"]
    assert theirs["judge"]["hash"] == bundled["speaker"]["hash"]
    for table in (bundled, theirs):
        assert set(table["methods"]) == {"checked", "learned", "krreg", "nearest", "random"}
        for m in table["methods"].values():
            for listener in ("soft", "strict"):
                assert sum(m[listener].values()) == pytest.approx(100.0)
                lo, hi = m[f"{listener}_correct_ci95"]
                assert lo <= m[listener]["correct"] <= hi
    assert bundled["methods"]["krreg"]["strict"]["none"] > 0  # KRREG is silent sometimes
    assert chart.stat().st_size > 5000
    assert len(dump.read_text().splitlines()) == report["targets"]


def test_eval_cli_refuses_self_judging_unless_asked(tmp_path: Path) -> None:
    data = need_shared("data", "vrd")
    copy = tmp_path / "copy.safetensors"
    refexp.Model.default().save(copy, {"source": "renamed"})
    r = run_eval("--data", str(data), "--judge", str(copy), "--limit", "5")
    assert r.returncode == 2
    assert "own words" in r.stderr and str(copy) in r.stderr and "default.safetensors" in r.stderr
    out = tmp_path / "r.json"
    r = run_eval(
        "--data", str(data), "--judge", str(copy), "--limit", "20", "--allow-self-judge",
        "--methods", "learned", "--json", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "SELF-JUDGED" in r.stdout
    assert json.loads(out.read_text())["tables"]["bundled"]["self_judged"] is True
    # Without any judge the bundled table cannot be judged.
    r = run_eval("--data", str(data), "--limit", "5")
    assert r.returncode == 2 and "outside judge" in r.stderr


def test_the_benchmark_reproduces_the_documented_figures(tmp_path: Path) -> None:
    data = need_shared("data", "vrd")
    authors = need_shared("models", "dogan2019")
    need_module("h5py")
    out = tmp_path / "r.json"
    r = run_eval("--data", str(data), "--authors", str(authors), "--json", str(out))
    assert r.returncode == 0, r.stderr
    report = json.loads(out.read_text())
    assert report["scenes"] == 594 and report["targets"] == 2432
    # The computation is deterministic: every table row of docs/evaluation.md is this run's,
    # figure for figure (rounded as printed).
    doc = (Path(__file__).parents[1] / "docs" / "evaluation.md").read_text().splitlines()
    rows = [line for line in markdown_report(report).splitlines() if line.startswith("| ")]
    assert len(rows) > 30
    missing = [row for row in rows if row not in doc]
    assert not missing, "docs/evaluation.md differs from the run:\n" + "\n".join(missing)
    # The paper's ordering on the authors' networks: learned beats KRREG and random, clearly.
    theirs = report["tables"]["authors"]["methods"]
    for other in ("krreg", "random"):
        assert theirs["learned"]["soft_correct_ci95"][0] > theirs[other]["soft_correct_ci95"][1]
    # The checked speaker beats every other method on both tables, under both listeners; what
    # it marks unique the outside judge resolves; it never falls silent.
    for table in report["tables"].values():
        m = table["methods"]
        for other in ("learned", "krreg", "nearest", "random"):
            for listener in ("soft", "strict"):
                ci = f"{listener}_correct_ci95"
                assert m["checked"][ci][0] > m[other][ci][1], (other, listener)
        assert m["checked"]["soft"]["none"] == 0.0
    ours = report["tables"]["bundled"]["methods"]
    checked = ours["checked"]
    # The speaker's targets: what it marks unique is found, it is rarely wrong, it talks
    # briefly, with references of other classes, never ambiguous ones.
    assert checked["unique"]["soft_correct"] >= 99.5
    assert checked["soft"]["wrong"] <= 1.5 and checked["strict"]["correct"] >= 92.0
    assert checked["not_unique"]["soft_wrong"] <= 15.0
    talk = checked["speech"]
    assert talk["ambiguous_references"] == 0 and talk["same_class_references"] <= 15.0
    assert talk["words_per_expression"] <= 7.0
    # The bundled model is mirror-equivariant: mirroring changes nothing beyond left/right.
    for method in ("learned", "krreg", "nearest"):
        assert ours[method]["mirror_changed"] == 0.0, method
