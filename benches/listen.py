"""The listener on what people say: phrasings of every kind, labelled by geometry.

For each scene (hand-written table scenes, and the VRD test scenes with ``--data``) and each
phrase kind, the benchmark finds the objects that the kind's geometry singles out with a
clear margin (the rules below, stricter than the listener's own), writes phrasings for them
from varied templates (casing, fillers such as "could you hand me", colour words, synonyms,
word order, punctuation) and asks `refexp.Scene.resolve` (the soft listener, the bundled
model) for each. Three groups:

* **unambiguous**: the geometry singles out one object; expected: that object;
* **ambiguous**: several objects fit equally (a plural, a class said alone, two objects side
  by side at the same end); expected: unclear, reason "ambiguous";
* **no fit**: nothing fits (a relation no object has to the reference, a class the scene lacks,
  no object at all); expected: unclear with the matching reason.

The labelling rules (box centres c, sizes w, h; "clearly" = by at least one mean box size):

* position: the object is clearly past every other of its class toward that side (for
  ordinals: clearly apart from both neighbours); middle: three in a row, clearly apart;
* relation: the target lies wholly to that side of the reference (its far edge past the
  reference's near edge) with overlap on the other axis, and every other object of its
  class has its centre on the other side of the reference's centre; the reference is the
  only one of its class, or said with a clear position ("the book on the right");
* next to / nearest to: the target's centre is at most half as far from the reference's as
  any other object of its class; far from: at least twice as far;
* between: the target's centre lies within the rectangle of the two references' centres,
  shrunk by a fifth, and no other object of its class lies within it grown by a fifth;
* nearest to you: the target's bottom edge is clearly the lowest in the image;
* no fit: every object of the class has its centre on the other side of the reference.

Reported: accuracy per kind and group, the time per call (medians: `Scene.resolve`, and
`refexp.resolve` from raw boxes, at N = 20).

    python benches/listen.py                              # hand-written scenes only
    python benches/listen.py --data ../shared/data/vrd    # and the VRD test scenes
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import refexp

PREFIXES = ("", "please give me ", "can you pick up ", "hand me ", "i want ", "could you grab ")
SUFFIXES = ("", " please", "?", ".", "!")
ARTICLES = ("the ", "the ", "that ", "this ")
COLOURS = ("", "", "red ", "blue ", "wooden ", "shiny ")
SIDES = {
    "left": ("the {a}left {l}", "the {a}{l} on the left", "the leftmost {a}{l}",
             "the {a}{l} on the far left", "{a}left {l}"),
    "right": ("the {a}right {l}", "the {a}{l} on the right", "the rightmost {a}{l}",
              "the {a}{l} on the far right", "the last {a}{l} on the right"),
    "top": ("the {a}top {l}", "the {a}{l} at the top", "the topmost {a}{l}", "the upper {a}{l}"),
    "bottom": ("the {a}bottom {l}", "the {a}{l} at the bottom", "the lower {a}{l}",
               "the lowest {a}{l}"),
}  # fmt: skip
ORDINALS = (("second", "2nd"), ("third", "3rd"))
WORDINGS = {
    "left_of": ("to the left of", "left of", "on the left of", "left to"),
    "right_of": ("to the right of", "right of", "on the right of", "right to"),
    "on_top_of": ("above", "over", "on top of", "on"),
    "at_bottom_of": ("below", "under", "beneath", "underneath"),
}
NEAR = ("next to", "beside", "near", "by", "close to", "nearest to", "closest to")
FAR = ("far from", "farthest from")
TO_YOU = ("nearest to you", "closest to you", "nearest to me")


@dataclass(frozen=True)
class Case:
    kind: str
    group: str
    words: str
    expected: int | None  # the target; None: unclear
    reason: str | None = None  # the reason an unclear answer must give


def centres(b: np.ndarray) -> np.ndarray:
    return b[:, :2] + b[:, 2:] / 2


def members(labels: list[str], key: str) -> list[int]:
    return [i for i, v in enumerate(labels) if refexp.label_key(v) == key]


def say(rng: random.Random, body: str) -> str:
    """A person's phrasing of ``body`` ("the cup ..."): filler, article, casing, punctuation."""
    words = (
        rng.choice(PREFIXES) + body.replace("the ", rng.choice(ARTICLES), 1) + rng.choice(SUFFIXES)
    )
    return rng.choice((str.lower, str.upper, str.capitalize, lambda s: s))(words)


def clearly_extreme(b: np.ndarray, group: list[int], t: int, axis: int, sign: int) -> bool:
    """Whether t is clearly (one mean size) past every other of ``group`` toward ``sign``."""
    c, size = centres(b), b[:, 2 + axis]
    return all(
        sign * (c[t, axis] - c[o, axis]) >= 0.5 * (size[t] + size[o]) for o in group if o != t
    )


def side_of(b: np.ndarray, t: int, v: int, rel: str) -> bool:
    """t wholly to that side of v, overlapping on the other axis."""
    x0, y0, w, h = b[t]
    rx, ry, rw, rh = b[v]
    if rel in ("left_of", "right_of"):
        overlap = y0 < ry + rh and ry < y0 + h
        return overlap and (x0 + w <= rx if rel == "left_of" else x0 >= rx + rw)
    overlap = x0 < rx + rw and rx < x0 + w
    return overlap and (y0 + h <= ry if rel == "on_top_of" else y0 >= ry + rh)


def other_side(b: np.ndarray, o: int, v: int, rel: str) -> bool:
    """o's centre on the other side of v's centre (clearly not ``rel``)."""
    c = centres(b)
    axis, sign = {"left_of": (0, 1), "right_of": (0, -1), "on_top_of": (1, 1),
                  "at_bottom_of": (1, -1)}[rel]  # fmt: skip
    return sign * (c[o, axis] - c[v, axis]) >= 0


def cases(boxes: np.ndarray, labels: list[str], rng: random.Random) -> list[Case]:
    """Every labelled phrasing of one scene (boxes xywh, normalised)."""
    out: list[Case] = []
    keys = [refexp.label_key(v) for v in labels]
    shown = [" ".join(v.replace("_", " ").split()) for v in labels]
    c = centres(boxes)
    classes = sorted(set(keys))

    def add(kind: str, group: str, body: str, expected: int | None, reason: str | None) -> None:
        out.append(Case(kind, group, say(rng, body), expected, reason))

    def ref_phrase(v: int) -> str | None:
        """The reference said clearly: alone in its class, or with a clear left/right."""
        group = members(labels, keys[v])
        if len(group) == 1:
            return f"the {shown[v]}"
        for side, sign in (("left", -1), ("right", 1)):
            if clearly_extreme(boxes, group, v, 0, sign):
                return f"the {shown[v]} on the {side}"
        return None

    for key in classes:
        group = members(labels, key)
        lab = shown[group[0]]
        a = rng.choice(COLOURS)
        if len(group) == 1:
            add("type", "unambiguous", f"the {a}{lab}", group[0], None)
            continue
        add("type", "ambiguous", f"the {a}{lab}", None, "ambiguous")
        plural = lab + ("es" if lab.endswith(("s", "x", "ch", "sh")) else "s")
        add("plural", "ambiguous", f"the {plural}", None, "ambiguous")
        for t in group:
            for side, (axis, sign) in {"left": (0, -1), "right": (0, 1), "top": (1, -1),
                                       "bottom": (1, 1)}.items():  # fmt: skip
                if clearly_extreme(boxes, group, t, axis, sign):
                    words = rng.choice(SIDES[side]).format(a=a, l=lab)
                    add("position", "unambiguous", words, t, None)
            order = sorted(group, key=lambda o: c[o, 0])
            k = order.index(t)
            gaps_ok = all(
                abs(c[t, 0] - c[o, 0]) >= 0.5 * (boxes[t, 2] + boxes[o, 2])
                for o in order[max(k - 1, 0) : k + 2]
                if o != t
            )
            if 1 <= k <= 2 and gaps_ok:
                nth = rng.choice(ORDINALS[k - 1])
                add("ordinal", "unambiguous", f"the {nth} {a}{lab} from the left", t, None)
            if len(group) == 3 and k == 1 and gaps_ok:
                add("middle", "unambiguous", rng.choice(
                    (f"the middle {lab}", f"the {lab} in the middle", f"the centre {lab}")
                ), t, None)  # fmt: skip
        # Two side by side at the same end: ambiguous.
        order = sorted(group, key=lambda o: c[o, 0])
        first, second = order[0], order[1]
        if abs(c[first, 0] - c[second, 0]) < 0.1 * (boxes[first, 2] + boxes[second, 2]) / 2:
            add("position", "ambiguous", f"the {lab} on the left", None, "ambiguous")
        # Relations, proximity, between: against references of other classes.
        refs = [v for v in range(len(labels)) if keys[v] != key]
        for v in refs:
            said = ref_phrase(v)
            if said is None:
                continue
            kind = "nested" if " on the " in said else "relation"
            for rel, wordings in WORDINGS.items():
                fit = [t for t in group if side_of(boxes, t, v, rel)]
                clear = [o for o in group if other_side(boxes, o, v, rel)]
                if len(fit) == 1 and len(clear) == len(group) - 1 and fit[0] not in clear:
                    add(kind, "unambiguous", f"the {a}{lab} {rng.choice(wordings)} {said}",
                        fit[0], None)  # fmt: skip
                if len(clear) == len(group) and kind == "relation":
                    add("relation", "no fit", f"the {lab} {rng.choice(wordings)} {said}",
                        None, "nothing fits")  # fmt: skip
            d = np.hypot(*(c[group] - c[v]).T)
            order_d = np.argsort(d)
            if d[order_d[0]] <= 0.5 * d[order_d[1]]:
                add("next to", "unambiguous", f"the {lab} {rng.choice(NEAR)} {said}",
                    group[order_d[0]], None)  # fmt: skip
            if d[order_d[-1]] >= 2.0 * d[order_d[-2]]:
                add("far from", "unambiguous", f"the {lab} {rng.choice(FAR)} {said}",
                    group[order_d[-1]], None)  # fmt: skip
        singles = [v for v in refs if len(members(labels, keys[v])) == 1]
        for i, u in enumerate(singles):
            for v in singles[i + 1 :]:
                lo, hi = np.minimum(c[u], c[v]), np.maximum(c[u], c[v])
                span = hi - lo
                inner = [
                    t
                    for t in group
                    if np.all(c[t] >= lo + span / 5) and np.all(c[t] <= hi - span / 5)
                ]
                outer = [
                    t
                    for t in group
                    if np.all(c[t] >= lo - span / 5) and np.all(c[t] <= hi + span / 5)
                ]
                if len(inner) == 1 and outer == inner:
                    words = f"the {lab} between the {shown[u]} and the {shown[v]}"
                    add("between", "unambiguous", words, inner[0], None)
        bottom = boxes[group, 1] + boxes[group, 3]
        o = np.argsort(-bottom)
        if bottom[o[0]] - bottom[o[1]] >= 0.5 * (boxes[group[o[0]], 3] + boxes[group[o[1]], 3]):
            add("to you", "unambiguous", f"the {lab} {rng.choice(TO_YOU)}", group[o[0]], None)
    absent = [w for w in ("giraffe", "toaster", "umbrella", "kettle") if w not in keys]
    add("not seen", "no fit", f"the {rng.choice(COLOURS)}{rng.choice(absent)}", None, "not seen")
    add("no object", "no fit", rng.choice(("", "hello", "um, that one?", "?!", "gracias")),
        None, None)  # fmt: skip
    return out


def hand_scenes() -> list[tuple[np.ndarray, list[str]]]:
    """Table-top scenes written by hand (boxes xywh, normalised)."""
    rows = [
        # Two bananas, a cup left of the right one, a book in front.
        ([[0.05, 0.40, 0.10, 0.10], [0.80, 0.40, 0.10, 0.10], [0.62, 0.42, 0.08, 0.08],
          [0.35, 0.70, 0.20, 0.15]], ["banana", "banana", "cup", "book"]),
        # Three cups in a row, a laptop right of the middle one, a plate far below.
        ([[0.05, 0.30, 0.08, 0.10], [0.40, 0.30, 0.08, 0.10], [0.80, 0.30, 0.08, 0.10],
          [0.52, 0.28, 0.12, 0.15], [0.00, 0.80, 1.00, 0.15]],
         ["cup", "cup", "cup", "laptop", "plate"]),
        # Two bottles, one on a shelf above the other; two books, left and right.
        ([[0.45, 0.05, 0.08, 0.20], [0.45, 0.60, 0.08, 0.20], [0.05, 0.62, 0.15, 0.12],
          [0.80, 0.62, 0.15, 0.12]], ["bottle", "bottle", "book", "book"]),
        # A row of four mugs and two spoons between them.
        ([[0.05, 0.50, 0.08, 0.10], [0.30, 0.50, 0.08, 0.10], [0.55, 0.50, 0.08, 0.10],
          [0.80, 0.50, 0.08, 0.10], [0.18, 0.52, 0.05, 0.06], [0.66, 0.80, 0.05, 0.06]],
         ["mug", "mug", "mug", "mug", "spoon", "spoon"]),
        # Two cups side by side at the left end (ambiguous), one far right, a kettle.
        ([[0.10, 0.30, 0.08, 0.10], [0.105, 0.55, 0.08, 0.10], [0.80, 0.40, 0.08, 0.10],
          [0.45, 0.35, 0.12, 0.20]], ["cup", "cup", "cup", "kettle"]),
        # Apples around a bowl; a knife between the bowl and the board.
        ([[0.30, 0.20, 0.08, 0.08], [0.60, 0.25, 0.08, 0.08], [0.40, 0.40, 0.20, 0.12],
          [0.70, 0.70, 0.25, 0.10], [0.58, 0.58, 0.06, 0.06], [0.10, 0.75, 0.06, 0.06]],
         ["apple", "apple", "bowl", "board", "knife", "knife"]),
    ]  # fmt: skip
    return [(np.asarray(b, np.float32), labels) for b, labels in rows]


def judge(scene: refexp.Scene, case: Case) -> bool:
    r = scene.resolve(case.words)
    if case.expected is not None:
        return r.referent == case.expected
    return r.referent is None and (case.reason is None or r.reason == case.reason)


def run(scenes: list[tuple[np.ndarray, list[str], str]], seed: int = 0) -> dict[str, Any]:
    rng = random.Random(seed)
    total: Counter[tuple[str, str]] = Counter()
    right: Counter[tuple[str, str]] = Counter()
    errors = 0
    misses: list[dict[str, Any]] = []
    for boxes, labels, source in scenes:
        scene = refexp.Scene(boxes, labels, box_format="xywh")
        for case in cases(boxes, labels, rng):
            try:
                ok = judge(scene, case)
            except refexp.RefexpError:
                errors += 1
                ok = False
            total[(source, case.group, case.kind)] += 1
            right[(source, case.group, case.kind)] += ok
            if not ok and len(misses) < 40:
                misses.append({"words": case.words, "expected": case.expected, "kind": case.kind})
    by: dict[str, Any] = {}
    for (source, group, kind), n in sorted(total.items()):
        by.setdefault(source, {}).setdefault(group, {})[kind] = {
            "cases": n,
            "correct": 100.0 * right[(source, group, kind)] / n,
        }
    groups = {}
    for g in ("unambiguous", "ambiguous", "no fit"):
        n = sum(v for k, v in total.items() if k[1] == g)
        groups[g] = {
            "cases": n,
            "correct": 100.0 * sum(v for k, v in right.items() if k[1] == g) / (n or 1),
        }
    return {"by_source": by, "groups": groups, "exceptions": errors, "misses": misses}


def timing(repeats: int = 2000, n: int = 20, seed: int = 0) -> dict[str, float]:
    """Median µs per call at N objects: ``Scene.resolve`` and ``refexp.resolve``."""
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 0.8
    boxes = np.hstack([xy, 0.05 + rng.random((n, 2)) * 0.1]).astype(np.float32)
    labels = [("cup", "book", "plate", "bottle")[i % 4] for i in range(n)]
    scene = refexp.Scene(boxes, labels, box_format="xywh")
    words = "could you hand me the cup to the left of the book on the right?"

    def median(f: Any) -> float:
        f()
        samples = []
        for _ in range(repeats):
            t0 = time.perf_counter_ns()
            f()
            samples.append(time.perf_counter_ns() - t0)
        return statistics.median(samples) / 1000.0

    return {
        "objects": n,
        "scene_resolve_us": median(lambda: scene.resolve(words)),
        "resolve_us": median(lambda: refexp.resolve(words, boxes, labels, box_format="xywh")),
    }


def markdown(report: dict[str, Any]) -> str:
    lines = [
        "| source | group | kind | phrasings | answered as expected |",
        "|---|---|---|---|---|",
    ]
    for source, groups in report["by_source"].items():
        for group, kinds in groups.items():
            for kind, r in kinds.items():
                lines.append(f"| {source} | {group} | {kind} | {r['cases']} | {r['correct']:.1f} |")
    for g, r in report["groups"].items():
        lines.append(f"| all | {g} | all | {r['cases']} | {r['correct']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", help="VRD folder (its test split is used)")
    ap.add_argument("--json", help="write the report here")
    ap.add_argument("--repeats", type=int, default=2000, help="timed calls")
    args = ap.parse_args()
    scenes = [(b, lab, "hand") for b, lab in hand_scenes()]
    if args.data:
        from refexp.data.annotations import load_images
        from refexp.research.evaluate import benchmark_scenes

        scenes += [
            (s.boxes, s.labels, "vrd")
            for s in benchmark_scenes(load_images(Path(args.data), "vrd", "test"))
        ]
    report = run(scenes)
    report["timing"] = timing(args.repeats)
    print(markdown(report), end="")
    t = report["timing"]
    print(
        f"\nexceptions: {report['exceptions']}; at N = {t['objects']}: Scene.resolve "
        f"{t['scene_resolve_us']:.1f} µs, refexp.resolve {t['resolve_us']:.1f} µs (medians)"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
