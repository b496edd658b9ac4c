"""The robot loop: how often the words change, and how often they are right, frame by frame.

Seeded sequences of 100 frames are made from the VRD test scenes. The world is still (the
scene's boxes); the detector is not:

* each box jitters by 1-3 % of its size per frame (a level drawn per object);
* 5 % of the detections are missed in each frame;
* in every other sequence ("entering/leaving"), an extra object of an ambiguous class enters
  part-way and leaves later.

Every frame, each detected object whose class appears more than once is described by:

* ``speaker (IoU)``: one `refexp.Speaker` per sequence, matching objects by IoU itself;
* ``speaker (ids)``: the same, given the true track ids;
* ``stateless``: `refexp.describe` on that frame alone.

Reported per method: changes of words per 100 frames per object (stable and
entering/leaving sequences apart), and the share of frames whose words the outside judge
(the authors' networks, never the speaking model) resolves to the right object on the true
scene of that frame, and the median cost of one call (ratio to stateless, same run).

    python benches/stream.py --data ../shared/data/vrd --authors ../shared/models/dogan2019
    python benches/stream.py ... --sequences 40 --json out.json
    python benches/stream.py --example examples/stream.jsonl   # writes the shipped example
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import refexp

FRAMES = 100
DROP = 0.05
JITTER = (0.01, 0.03)


@dataclass
class Frame:
    """One frame: what the detector saw (boxes xywh, labels, true ids) and the truth."""

    boxes: np.ndarray
    labels: list[str]
    ids: list[int]
    true_boxes: np.ndarray
    true_labels: list[str]
    true_ids: list[int]


def sequence(
    boxes: np.ndarray, labels: list[str], seed: int, dynamic: bool, frames: int = FRAMES
) -> list[Frame]:
    """A seeded sequence over one still scene (boxes: normalised xywh)."""
    rng = np.random.default_rng(seed)
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    labels = list(labels)
    extra: tuple[int, int] | None = None
    if dynamic:
        # A copy of an ambiguous-class object, moved to a random spot, for part of the run.
        counts = {v: labels.count(v) for v in labels}
        pick = [i for i, v in enumerate(labels) if counts[v] > 1] or list(range(len(labels)))
        src = int(rng.choice(pick))
        w, h = boxes[src, 2], boxes[src, 3]
        new = [rng.uniform(0, max(1 - w, 1e-3)), rng.uniform(0, max(1 - h, 1e-3)), w, h]
        boxes = np.vstack([boxes, new])
        labels.append(labels[src])
        start = int(rng.integers(10, frames // 2))
        extra = (start, int(rng.integers(start + 10, frames)))
    n = len(labels)
    level = rng.uniform(*JITTER, size=n)
    out = []
    for f in range(frames):
        present = [i for i in range(n) if extra is None or i < n - 1 or extra[0] <= f < extra[1]]
        truth = boxes[present]
        seen = [i for i in present if rng.random() >= DROP]
        if not seen:
            seen = present[:1]
        b = boxes[seen].copy()
        size = np.repeat(b[:, 2:], 2, axis=1)
        b += rng.normal(0.0, 1.0, b.shape) * size * level[seen, None]
        b[:, 2:] = np.clip(b[:, 2:], 1e-3, 1.0)
        b[:, :2] = np.clip(b[:, :2], 0.0, 1.0 - b[:, 2:])
        out.append(
            Frame(
                b.astype(np.float32),
                [labels[i] for i in seen],
                seen,
                truth,
                [labels[i] for i in present],
                present,
            )
        )
    return out


def run(scenes: list[Any], judge: refexp.Model, count: int) -> dict[str, Any]:
    methods = ("speaker (IoU)", "speaker (ids)", "stateless")
    tallies = {
        m: {"stable": [0, 0], "dynamic": [0, 0], "correct": 0, "judged": 0, "ns": []}
        for m in methods
    }
    used = 0
    for k, sc in enumerate(scenes):
        if used == count:
            break
        counts = {v: sc.labels.count(v) for v in sc.labels}
        if len(sc.labels) < 3 or max(counts.values()) < 2 or len(sc.labels) > 20:
            continue
        dynamic = used % 2 == 1
        frames = sequence(sc.boxes, sc.labels, seed=k, dynamic=dynamic)
        used += 1
        kind = "dynamic" if dynamic else "stable"
        speakers = {"speaker (IoU)": refexp.Speaker(), "speaker (ids)": refexp.Speaker()}
        last: dict[tuple[str, int], str] = {}
        for f, fr in enumerate(frames):
            for j, tid in enumerate(fr.ids):
                if fr.labels.count(fr.labels[j]) < 2 and fr.true_labels.count(fr.labels[j]) < 2:
                    continue
                for m in methods:
                    t0 = time.perf_counter_ns()
                    if m == "stateless":
                        e = refexp.describe(fr.boxes, fr.labels, j, box_format="xywh")
                    else:
                        ids = fr.ids if m == "speaker (ids)" else None
                        e = speakers[m].describe(
                            fr.boxes, fr.labels, j, track_ids=ids, frame_id=f, box_format="xywh"
                        )
                    tallies[m]["ns"].append(time.perf_counter_ns() - t0)
                    key = (m, tid)
                    frames_changes = tallies[m][kind]
                    if key in last:
                        frames_changes[0] += e.text != last[key]
                        frames_changes[1] += 1
                    last[key] = e.text
                    # The true scene of this frame: where is the object the words name?
                    truth_index = fr.true_ids.index(tid)
                    res = refexp.resolve(
                        e.text, fr.true_boxes, fr.true_labels, model=judge, box_format="xywh"
                    )
                    tallies[m]["judged"] += 1
                    tallies[m]["correct"] += res.referent == truth_index
    base = statistics.median(tallies["stateless"]["ns"])
    rows = {}
    for m, t in tallies.items():
        med = statistics.median(t["ns"])
        rows[m] = {
            "changes_per_100_stable": 100 * t["stable"][0] / max(t["stable"][1], 1),
            "changes_per_100_entering_leaving": 100 * t["dynamic"][0] / max(t["dynamic"][1], 1),
            "correct": 100 * t["correct"] / max(t["judged"], 1),
            "frames_judged": t["judged"],
            "median_us": med / 1000,
            "cost_ratio": med / base,
        }
    return {"sequences": used, "frames": FRAMES, "rows": rows}


def format_rows(report: dict[str, Any]) -> str:
    lines = [
        f"{report['sequences']} sequences of {report['frames']} frames "
        "(jitter 1-3 %, 5 % missed, every other one with an object entering and leaving)",
        "",
        "| method | changes / 100 frames (stable) | changes / 100 frames (entering/leaving) "
        "| judge: correct % | median µs / call | cost vs stateless |",
        "|---|---|---|---|---|---|",
    ]
    for m, r in report["rows"].items():
        lines.append(
            f"| {m} | {r['changes_per_100_stable']:.2f} | "
            f"{r['changes_per_100_entering_leaving']:.2f} | {r['correct']:.1f} | "
            f"{r['median_us']:.1f} | {r['cost_ratio']:.2f}x |"
        )
    return "\n".join(lines)


def write_example(path: Path) -> None:
    """The shipped example stream: the example scene, 60 frames, one banana missed now and
    then, the apple leaving for a while (pixels, as a detector gives them)."""
    doc = json.loads((Path(__file__).parents[1] / "examples/ambiguous_scene.json").read_text())
    w, h = doc["image_size"]
    xyxy = np.array([o["box"] for o in doc["objects"]], dtype=np.float64)
    xywh = np.hstack([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]]) / [w, h, w, h]
    labels = [o["label"] for o in doc["objects"]]
    frames = sequence(xywh, labels, seed=7, dynamic=False, frames=60)
    with path.open("w", encoding="utf-8") as f:
        for k, fr in enumerate(frames):
            objs = []
            for b, lab, tid in zip(fr.boxes, fr.labels, fr.ids):
                if lab == "apple" and 25 <= k < 40:
                    continue
                x, y, bw, bh = (float(v) for v in b)
                box = [round(v, 1) for v in (x * w, y * h, (x + bw) * w, (y + bh) * h)]
                objs.append({"label": lab, "box": box, "track": tid})
            f.write(json.dumps({"image_size": [w, h], "objects": objs}) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", help="VRD folder (test split used)")
    ap.add_argument("--authors", help="folder with RPN.hdf5 and RIN.hdf5, or a .safetensors")
    ap.add_argument("--sequences", type=int, default=100)
    ap.add_argument("--json", help="write the report here")
    ap.add_argument("--example", help="only write the example stream to this path")
    args = ap.parse_args()
    if args.example:
        write_example(Path(args.example))
        print(f"wrote {args.example}")
        return
    if not (args.data and args.authors):
        ap.error("--data and --authors are needed (or --example)")
    from refexp.data.annotations import load_images
    from refexp.research.evaluate import benchmark_scenes

    a = Path(args.authors)
    judge = refexp.convert_keras(a / "RPN.hdf5", a / "RIN.hdf5") if a.is_dir() else refexp.Model(a)
    scenes = benchmark_scenes(load_images(Path(args.data), "vrd", "test"))
    report = run(scenes, judge, args.sequences)
    print(format_rows(report))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
