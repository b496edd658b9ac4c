"""The ``refexp`` command line. Data goes to stdout, diagnostics to stderr; on error the exit
code is 2 with a one-line message."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from ._convert import to_xyxy
from .api import FRAMES, METHODS, describe, describe_all
from .errors import InputError, RefexpError
from .evaluate import METHODS as EVAL_METHODS
from .model import Model
from .scene_file import load_scene
from .scenes import SOURCES

EPILOG_DESCRIBE = """\
examples:
  refexp describe examples/ambiguous_scene.json --target 2
  refexp describe scene.json --target 0 --method krreg --json
  refexp describe scene.json --all --model dogan2019.safetensors
  refexp describe photo.jpg --detector centernet.onnx --label banana --point 540,350
  refexp describe photo.jpg --detector maskrcnn --box 430,100,530,210

INPUT is a scene file (.json) or an image; an image goes through the detector first
(--detector PATH.onnx or 'maskrcnn', or the environment variable REFEXP_DETECTOR).
The target: --target N, --label L (with --point X,Y when there are several), --point X,Y
(the smallest box containing it), --box X1,Y1,X2,Y2 (the highest IoU), or --all.
Points and boxes are in the scene's own coordinates (pixels for images).

--method: checked (the default: words checked by both listeners; forms "the cup", "the cup
to the left of the book", "the cup on the left", "the second cup from the top", "... the book
and behind the plate"), learned (the paper) or krreg (the baseline).

--frame facing speaks for a listener facing the camera (left and right, in front of and
behind swap); --personal says positions as "on your left". A scene file's per-object
"depth" (metres) decides in front of / behind.

JSON output (--json): one object per expression with the keys text, target, target_label,
form, relation, relations, reference, references, reference_label, position, presence,
informativeness, margin, unique, found, method, frame, continuity; with --all a list.
"""

EPILOG_DRAW = """\
examples:
  refexp draw photo.jpg --detector centernet.onnx --label banana --point 540,350 --out out.png
  refexp draw examples/ambiguous_scene.json --target 2 --out out.png

Draws every box with its index and label, the target (green) and the reference (orange),
and the expression as a caption. A scene file without a photo is drawn on a white canvas.
Prints the expression; the picture goes to --out.
"""

EPILOG_DETECT = """\
example:
  refexp detect photo.jpg --detector centernet.onnx > scene.json
  refexp describe scene.json --label cup

Prints the detections as a scene file (image_size, box_format "xyxy", objects with label,
box and _score), which `refexp describe` reads.
"""

EPILOG_TRAIN = """\
examples:
  refexp train --data ../shared/data/vrd --format vrd --out model.safetensors
  refexp train --data ../shared/data/vrd --data ../shared/data/25vrd --rpn-output sigmoid \\
      --mirror --cv 0 --out model.safetensors
  refexp train --data ../shared/data/vrd --cv 10 --peer dogan2019.safetensors --report r.json
  refexp train --data visual_genome/ --format vg --out vg.safetensors
"""

EPILOG_EVAL = """\
examples:
  refexp evaluate-model --data ../shared/data/vrd --model a.safetensors --model b.safetensors
  refexp evaluate-model --data ../shared/data/25vrd --model a.safetensors
"""

EPILOG_EVALUATE = """\
examples:
  refexp eval --data ../shared/data/vrd --authors ../shared/models/dogan2019 --plot eval.png
  refexp eval --data ../shared/data/vrd --methods learned,krreg --judge other.safetensors
  refexp eval --data vg/ --format vg --split test --authors dogan2019 --json eval.json

One table per speaker model: "bundled" (the bundled or --model model) and, with --authors
(a folder with RPN.hdf5 and RIN.hdf5, or a converted .safetensors), "authors". Within a
table every method (learned, krreg, nearest, random) takes its relations from that model,
and one judge scores all of it: the authors' networks (or --judge) judge the bundled table,
the bundled model judges the authors' table. A judge whose weights equal the speaker's
(same content hash) is an error, unless --allow-self-judge, which marks the table
self-judged. Both listeners score every row; "correct" carries a 95% bootstrap interval.
"""

EPILOG_CLARIFY = """\
examples:
  refexp clarify examples/ambiguous_scene.json "the banana"
  refexp clarify scene.json "the cup to the left of the book" --frame facing --json

Prints what the listener understood: the object's index when the words are clear, else a
question that names each candidate by unambiguous words ("Do you mean the banana to the
left of the apple or the banana to the right of the scissors?"). Exit code 0 when clear,
1 when a question is asked.
"""

EPILOG_REPLAY = """\
examples:
  refexp replay examples/stream.jsonl --target-track 2
  refexp replay frames.jsonl --target-track 7 --iou --frame facing --json

FRAMES.jsonl holds one scene per line (the scene-file schema, see refexp.scene_file), each
object with an integer "track" id and optionally a "depth" in metres. Every frame goes
through one refexp.Speaker; the object with --target-track is described. Prints one line
per frame (frame number, continuity, words; "*" marks a change of words) and a summary.
--iou hands the speaker no track ids: it matches objects by IoU itself (the target is still
found by its id in the file).
"""

EPILOG_SCENES = """\
examples:
  refexp scenes --from coco annotations/instances_val2017.json -o coco-val.jsonl
  refexp scenes --from vrd ../shared/data/vrd --split test -o vrd-test.jsonl
  refexp scenes --from 25vrd ../shared/data/25vrd -o 25vrd/ --shard-size 5000
  refexp scenes --from openimages validation_objects.csv --classes class_names.csv -o oi.jsonl
  refexp scenes --from folder my_scenes/ -o -

Writes one scene per line (the scene-file schema plus "id", and "image" where known): to a
.jsonl file, to stdout (-), or into a folder as shards part-00000.jsonl, ... COCO is read
by the engine as a stream of records (the document is never held in memory).
"""

EPILOG_ANNOTATE = """\
examples:
  refexp annotate coco-val.jsonl -o coco-val.parquet
  refexp annotate scenes/ -o out.jsonl --targets all --method learned --resume
  refexp annotate scenes/ -o out.parquet --ray auto          # on a Ray cluster

Writes OUT/part-00000.parquet, ... (or .jsonl, by OUT's suffix): one row per described
object with scene_id, object, label, box, text, form, relations, reference, unique,
margin, method, model; OUT/_errors.jsonl lists bad scenes by file and line, and
OUT/_summary.json the counts (pyarrow and Ray read OUT as one table). Parquet needs
the 'annotate' extra, --ray the 'scale' extra.
"""

EPILOG_CONVERT = """\
example:
  refexp convert-keras RPN.hdf5 RIN.hdf5 -o dogan2019.safetensors
"""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="refexp",
        description="Unambiguous spatial referring expressions: 'the cup to the left of the book'.",
    )
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser(
        "describe",
        help="describe an object of a scene file or a photo",
        epilog=EPILOG_DESCRIBE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _scene_args(d, allow_all=True)
    d.add_argument("--json", action="store_true", help="print JSON instead of the sentence")

    w = sub.add_parser(
        "draw",
        help="draw the expression over the photo (needs Pillow: the viz extra)",
        epilog=EPILOG_DRAW,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _scene_args(w, allow_all=False)
    w.add_argument("--out", "-o", required=True, help="output image (.png, .jpg)")

    x = sub.add_parser(
        "detect",
        help="detect objects in a photo and print them as a scene file",
        epilog=EPILOG_DETECT,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    x.add_argument("image")
    x.add_argument("--detector", help="PATH.onnx or 'maskrcnn' (default: $REFEXP_DETECTOR)")
    x.add_argument("--score", type=float, default=None, help="score threshold (default 0.3)")

    q = sub.add_parser(
        "clarify",
        help="what a person's words mean, or the question to ask back when they are unclear",
        epilog=EPILOG_CLARIFY,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    q.add_argument("input", help="scene file (.json) or an image")
    q.add_argument("words", help='what the person said, e.g. "the cup left of the book"')
    q.add_argument("--detector", help="for images: PATH.onnx or 'maskrcnn' ($REFEXP_DETECTOR)")
    q.add_argument("--score", type=float, default=None, help="detector score threshold (0.3)")
    q.add_argument("--model", help="weights file (default: the bundled model)")
    _view_args(q)
    q.add_argument("--json", action="store_true", help="print JSON")
    r = sub.add_parser(
        "replay",
        help="run a recorded stream of detections through refexp.Speaker",
        epilog=EPILOG_REPLAY,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("frames", help="JSON Lines file: one scene per frame")
    r.add_argument("--target-track", type=int, required=True, help="track id of the object")
    r.add_argument("--iou", action="store_true", help="match objects by IoU, not by track id")
    r.add_argument("--method", choices=list(METHODS), default=METHODS[0])
    r.add_argument("--model", help="weights file (default: the bundled model)")
    r.add_argument("--switch-after", type=int, default=5, help="frames a better choice holds")
    _view_args(r)
    r.add_argument("--json", action="store_true", help="print one JSON object per frame")
    sc = sub.add_parser(
        "scenes",
        help="convert a dataset into a scene set (JSON Lines, one scene per line)",
        epilog=EPILOG_SCENES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sc.add_argument("input", help="the dataset: a file or a folder")
    sc.add_argument("--from", dest="source", required=True, choices=list(SOURCES))
    sc.add_argument("-o", "--out", required=True, help="FILE.jsonl, a folder for shards, or -")
    sc.add_argument("--split", default="all", help="for vrd (train/test), vg and 25vrd")
    sc.add_argument("--classes", help="openimages: a MID,name CSV of class names")
    sc.add_argument("--shard-size", type=int, default=100_000, help="scenes per shard")
    an = sub.add_parser(
        "annotate",
        help="a referring expression for every ambiguous object of a scene set",
        epilog=EPILOG_ANNOTATE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    an.add_argument("scenes", help="a .jsonl scene set or a folder of .jsonl shards")
    an.add_argument("-o", "--out", required=True, help="output folder: NAME.parquet or NAME.jsonl")
    an.add_argument("--targets", choices=["ambiguous", "all"], default="ambiguous")
    an.add_argument("--method", choices=list(METHODS), default=METHODS[0])
    an.add_argument("--model", help="weights file (default: the bundled model)")
    an.add_argument("--threshold", type=float, default=0.5, help="RPN presence threshold T")
    an.add_argument("--chunk-size", type=int, default=10_000, help="scenes per output file")
    an.add_argument("--resume", action="store_true", help="skip the chunks already written")
    an.add_argument("--ray", help="Ray cluster address, 'auto', or 'local'")
    an.add_argument("--workers", type=int, help="Ray workers (default: the cluster's CPUs)")
    an.add_argument("--no-progress", action="store_true", help="no progress bar")
    _view_args(an)
    c = sub.add_parser(
        "convert-keras",
        help="convert the paper authors' Keras RPN/RIN into a refexp weights file",
        epilog=EPILOG_CONVERT,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    c.add_argument("rpn", help="RPN.hdf5")
    c.add_argument("rin", help="RIN.hdf5")
    c.add_argument("-o", "--out", required=True, help="output .safetensors file")
    t = sub.add_parser(
        "train",
        help="train RPN and RIN on relation annotations (needs the train extra)",
        epilog=EPILOG_TRAIN,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    t.add_argument(
        "--data",
        required=True,
        action="append",
        help="dataset folder (VRD, Visual Genome or 2.5VRD; repeatable to mix them)",
    )
    t.add_argument(
        "--format",
        choices=["vrd", "vg", "25vrd"],
        help="the dataset's format (default: detected from its files; one --data only)",
    )
    t.add_argument(
        "--mapping", help="predicate mapping: vrd, vrd-with-on, vg, 25vrd or a JSON file"
    )
    t.add_argument(
        "--rpn-output",
        choices=["softmax", "sigmoid"],
        default="softmax",
        help="RPN output: softmax (the paper) or sigmoid (multi-label)",
    )
    t.add_argument(
        "--mirror",
        action="store_true",
        help="tie the weights so the model is mirror-equivariant by construction",
    )
    t.add_argument(
        "--exclusive-plane",
        action="store_true",
        help="sigmoid RPN: an annotated in-plane relation excludes the other three",
    )
    t.add_argument(
        "--calibrate-precision",
        type=float,
        default=0.9,
        help="sigmoid RPN: front/behind said at this precision on held-in depth orders "
        "(0: no calibration; default 0.9)",
    )
    t.add_argument("--out", help="output .safetensors file")
    t.add_argument("--cv", type=int, default=10, help="cross-validation folds (0: none)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--peer", help="a refexp model to compare with on the same test sets")
    t.add_argument("--report", help="write the full report (JSON) here")
    t.add_argument("--max-epochs", type=int, default=300)
    t.add_argument(
        "--input-dropout",
        type=float,
        default=0.0,
        help="dropout on RPN's inputs (the paper: 0.2; see README)",
    )

    v = sub.add_parser(
        "eval",
        help="benchmark the methods with simulated listeners on annotated scenes",
        epilog=EPILOG_EVALUATE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    v.add_argument("--data", required=True, help="dataset folder (VRD or Visual Genome)")
    v.add_argument("--format", choices=["vrd", "vg"], default="vrd")
    v.add_argument(
        "--split", default="test", help="train, test (default) or all (VG: by image-id hash)"
    )
    v.add_argument("--mapping", help="predicate mapping (default: the format's)")
    v.add_argument("--methods", default=",".join(EVAL_METHODS), help="comma-separated")
    v.add_argument("--model", help="the bundled table's speaker model (default: bundled)")
    v.add_argument(
        "--authors", help="the authors' networks: folder with RPN/RIN.hdf5 or a .safetensors"
    )
    v.add_argument("--judge", help="the bundled table's judge (default: the authors' networks)")
    v.add_argument(
        "--allow-self-judge",
        action="store_true",
        help="let a model judge its own words (the table is marked self-judged)",
    )
    v.add_argument("--threshold", type=float, default=0.5, help="RPN presence threshold T")
    v.add_argument(
        "--check-margin",
        type=float,
        help="the lead the checked speaker requires (default: refexp.DEFAULT_CHECK_MARGIN)",
    )
    v.add_argument("--sigma", type=float, default=0.3, help="soft listener distance scale")
    v.add_argument("--margin", type=float, default=0.1, help="soft listener tie margin")
    v.add_argument("--bootstrap", type=int, default=1000, help="bootstrap resamples (CIs)")
    v.add_argument("--limit", type=int, help="only the first N scenes")
    v.add_argument("--json", help="write the full report here")
    v.add_argument("--plot", help="write the bar chart here (PNG; needs matplotlib)")
    v.add_argument("--markdown", help="write the tables as Markdown here (as in the README)")
    v.add_argument("--dump", help="write one JSON line per target here")

    e = sub.add_parser(
        "evaluate-model",
        help="accuracy table of any refexp model on a dataset's test split",
        epilog=EPILOG_EVAL,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    e.add_argument("--data", required=True)
    e.add_argument("--format", choices=["vrd", "vg", "25vrd"], help="default: detected")
    e.add_argument("--mapping")
    e.add_argument("--model", required=True, action="append", help="repeatable")
    e.add_argument("--json", action="store_true")
    return p


def _train(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .train.fit import FitConfig
    from .train.pipeline import format_table, run_training

    peer = Model(args.peer) if args.peer else None
    cfg = FitConfig(
        seed=args.seed,
        max_epochs=args.max_epochs,
        input_dropout=args.input_dropout,
        rpn_output=args.rpn_output,
        mirror=args.mirror,
        exclusive_plane=args.exclusive_plane,
        calibrate_precision=args.calibrate_precision or None,
    )
    if args.format and len(args.data) > 1:
        raise InputError("--format applies to one --data; several are detected from their files")
    report = run_training(
        [(Path(d), args.format) for d in args.data],
        None,
        Path(args.out) if args.out else None,
        args.mapping,
        args.cv,
        args.seed,
        peer,
        cfg,
    )
    report.pop("_model")
    print(format_table(report))
    if args.report:
        Path(args.report).write_text(json.dumps(report, indent=2))
        print(f"report written to {args.report}", file=sys.stderr)
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .train.data import RELATIONS, detect_format, load_images
    from .train.pipeline import depth_metrics, evaluate_model, test_sets

    images = load_images(Path(args.data), args.format, "test", args.mapping)
    if (args.format or detect_format(args.data)) == "25vrd":
        rows = {m: depth_metrics(Model(m), images) for m in args.model}
        if args.json:
            print(json.dumps(rows, indent=2))
            return 0
        print(f"{len(images)} test images of 2.5VRD (front/behind said at T = 0.5)")
        print(
            f"{'model':40}{'pairs':>7}{'order':>8}{'bottom-edge':>13}{'recall':>8}{'precision':>11}"
        )
        for m, d in rows.items():
            print(
                f"{m[-40:]:40}{d['pairs']:>7}{100 * d['order_accuracy']:>8.1f}"
                f"{100 * d['bottom_edge_rule']:>13.1f}{100 * d['recall']:>8.1f}"
                f"{100 * d['precision']:>11.1f}"
            )
        return 0
    rpn_test, rin_test = test_sets(images, 0)
    rows = {m: evaluate_model(Model(m), rpn_test, rin_test) for m in args.model}
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{len(images)} test images, {len(rpn_test)} RPN pairs, {len(rin_test)} RIN pairs")
    print(f"{'model':40}{'RPN':>8}{'RIN':>8}   " + " ".join(f"{k:>12}" for k in RELATIONS))
    for m, r in rows.items():
        per = " ".join(f"{100 * r['rpn_per_relation'][k]:>12.1f}" for k in RELATIONS)
        print(f"{m[-40:]:40}{100 * r['rpn_accuracy']:>8.2f}{100 * r['rin_accuracy']:>8.2f}   {per}")
    return 0


def _scene_args(p: argparse.ArgumentParser, allow_all: bool) -> None:
    p.add_argument("input", help="scene file (.json, schema: refexp.scene_file) or an image")
    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument("--target", "-t", type=int, help="index of the object to describe")
    who.add_argument("--label", "-l", help="class name of the object (with --point if several)")
    who.add_argument("--box", type=_numbers(4), help="X1,Y1,X2,Y2: the object overlapping it most")
    if allow_all:
        who.add_argument("--all", action="store_true", help="describe every object")
    p.add_argument("--point", type=_numbers(2), help="X,Y: the smallest object containing it")
    p.add_argument("--detector", help="for images: PATH.onnx or 'maskrcnn' ($REFEXP_DETECTOR)")
    p.add_argument("--score", type=float, default=None, help="detector score threshold (0.3)")
    p.add_argument("--method", choices=list(METHODS), default=METHODS[0])
    p.add_argument("--model", help="weights file (default: the bundled model)")
    p.add_argument("--threshold", type=float, default=0.5, help="RPN presence threshold T")
    _view_args(p)


def _view_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--frame",
        choices=list(FRAMES),
        default="camera",
        help="camera (image-left is left) or facing (a listener facing the camera)",
    )
    p.add_argument("--personal", action="store_true", help='positions say "on your left"')


def _numbers(count: int) -> Any:
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        if len(values) != count:
            raise argparse.ArgumentTypeError(f"expected {count} comma-separated numbers")
        return values

    return parse


def _load(args: argparse.Namespace) -> tuple[Any, list[list[float]], list[str], dict[str, Any]]:
    """(image or None, xyxy boxes in the input's frame, labels, describe keyword arguments)."""
    if str(args.input).lower().endswith(".json"):
        scene = load_scene(args.input)
        boxes = to_xyxy(scene.boxes, scene.box_format).tolist()
        kw = {"image_size": scene.image_size, "box_format": "xyxy", "depth": scene.depth}
        return None, boxes, scene.labels, kw
    from .detect import detect, load_image

    image = load_image(args.input)
    dets = detect(image, args.detector, args.score)
    if len(dets) == 0:
        raise InputError(f"the detector found no object in {args.input}")
    print(
        f"{len(dets)} objects: "
        + ", ".join(
            f"{i}:{lab}({s:.2f})" for i, (lab, s) in enumerate(zip(dets.labels, dets.scores))
        ),
        file=sys.stderr,
    )
    kw = {"image_size": dets.image_size, "box_format": "xyxy", "depth": None}
    return image, dets.boxes.tolist(), dets.labels, kw


def _target(args: argparse.Namespace, boxes: list[list[float]], labels: list[str]) -> int:
    from .targets import select_target

    return select_target(
        boxes, labels, index=args.target, label=args.label, point=args.point, box=args.box
    )


def _describe(args: argparse.Namespace) -> int:
    _, boxes, labels, kw = _load(args)
    model = Model(args.model) if args.model else None
    common = dict(
        method=args.method,
        model=model,
        threshold=args.threshold,
        frame=args.frame,
        personal=args.personal,
        **kw,
    )
    if args.all:
        exprs = describe_all(boxes, labels, **common)
        if args.json:
            print(json.dumps([e.to_dict() for e in exprs], indent=2))
        else:
            for e in exprs:
                print(f"{e.target}\t{e.text or '(no expression)'}")
        return 0
    e = describe(boxes, labels, _target(args, boxes, labels), **common)
    if args.json:
        print(json.dumps(e.to_dict(), indent=2))
    elif e.found:
        print(e.text)
    else:
        print(f"{args.method} found no expression for object {e.target}", file=sys.stderr)
        return 1
    return 0


def _draw(args: argparse.Namespace) -> int:
    from .draw import draw_expression

    image, boxes, labels, kw = _load(args)
    model = Model(args.model) if args.model else None
    e = describe(
        boxes,
        labels,
        _target(args, boxes, labels),
        method=args.method,
        model=model,
        threshold=args.threshold,
        frame=args.frame,
        personal=args.personal,
        **kw,
    )
    size = kw["image_size"]
    if image is None and size is None:
        # A normalised scene: draw it on a 640 x 480 canvas.
        size = (640.0, 480.0)
        boxes = [[v * s for v, s in zip(b, size * 2)] for b in boxes]
    draw_expression(image, boxes, labels, e, args.out, image_size=size)
    print(e.text or "(no expression)")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _detect(args: argparse.Namespace) -> int:
    from .detect import detect

    dets = detect(args.image, args.detector, args.score)
    doc = dets.to_dict()
    for o in doc["objects"]:
        o["_score"] = o.pop("score")
    print(json.dumps(doc, indent=2))
    return 0


def _authors_model(path: str) -> Model:
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        from .keras import convert_keras

        return convert_keras(p / "RPN.hdf5", p / "RIN.hdf5")
    return Model(p)


def _eval(args: argparse.Namespace) -> int:
    from . import evaluate as ev
    from .train.data import load_images

    wanted = [m.strip() for m in args.methods.split(",") if m.strip()]
    ours = Model(args.model) if args.model else Model.default()
    authors = _authors_model(args.authors) if args.authors else None
    judge = Model(args.judge) if args.judge else authors
    if judge is None:
        raise InputError(
            "the bundled model's table needs an outside judge: --authors DIR or --judge MODEL"
        )
    allow = args.allow_self_judge
    tables = [
        ev.Table(
            "bundled",
            ours,
            judge,
            ev.methods_for(ours, args.threshold, wanted, args.check_margin),
            allow,
        )
    ]
    if authors is not None:
        tables.append(
            ev.Table(
                "authors",
                authors,
                ours,
                ev.methods_for(authors, args.threshold, wanted, args.check_margin),
                allow,
            )
        )
    images = load_images(args.data, args.format, args.split, args.mapping)
    scenes = ev.benchmark_scenes(images[: args.limit] if args.limit else images)
    dump, handle = ev.write_dump(args.dump) if args.dump else (None, None)
    try:
        report = ev.evaluate(
            scenes,
            tables,
            args.sigma,
            args.margin,
            dump=dump,
            progress=sys.stderr.isatty(),
            resamples=args.bootstrap,
        )
    finally:
        if handle is not None:
            handle.close()
    report["data"] = {"path": str(args.data), "format": args.format, "split": args.split}
    report["threshold"] = args.threshold
    print(ev.format_report(report))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(report, f, indent=2)
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as f:
            f.write(ev.markdown_report(report))
    if args.plot:
        ev.plot_report(report, args.plot)
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


def _clarify(args: argparse.Namespace) -> int:
    from .listen import clarify

    _, boxes, labels, kw = _load(args)
    model = Model(args.model) if args.model else None
    c = clarify(
        args.words, boxes, labels, model=model, frame=args.frame, personal=args.personal, **kw
    )
    if args.json:
        doc = {
            "question": c.question,
            "candidates": list(c.candidates),
            "expressions": [e.text for e in c.expressions],
            "referent": c.resolution.referent,
            "lead": c.resolution.lead,
        }
        print(json.dumps(doc, indent=2))
    elif c.question is None:
        print(f"{c.candidates[0]}\t{labels[c.candidates[0]]}")
    else:
        print(c.question)
    return 0 if c.question is None else 1


def _replay(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .scene_file import parse_scene_text
    from .stream import Speaker

    model = Model(args.model) if args.model else None
    speaker = Speaker(
        model=model,
        method=args.method,
        frame=args.frame,
        personal=args.personal,
        switch_after=args.switch_after,
    )
    path = Path(args.frames)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read {str(path)!r}: {e}") from e
    frames = said = changes = 0
    last = None
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        scene = parse_scene_text(line, f"{path}:{number}")
        if scene.track_ids is None:
            raise InputError(f"{path}:{number}: every object needs a 'track' id for replay")
        frames += 1
        if args.target_track not in scene.track_ids:
            row: dict[str, Any] = {"frame": frames, "text": None, "continuity": "not in view"}
        else:
            said_now = speaker.describe(
                scene.boxes,
                scene.labels,
                scene.track_ids.index(args.target_track),
                track_ids=None if args.iou else scene.track_ids,
                depth=scene.depth,
                **scene.kwargs(),
            )
            said += 1
            changed = last is not None and said_now.text != last
            changes += changed
            last = said_now.text
            row = {
                "frame": frames,
                "text": said_now.text,
                "continuity": said_now.continuity,
                "changed": changed,
            }
        if args.json:
            print(json.dumps(row))
        else:
            mark = "*" if row.get("changed") else " "
            print(f"{row['frame']:>5} {mark} {row['continuity']:<12} {row['text'] or ''}")
    if not args.json:
        print(
            f"{frames} frames, target in view in {said}, {changes} changes of words",
            file=sys.stderr,
        )
    return 0


def _scenes(args: argparse.Namespace) -> int:
    from .scenes import iter_lines, write_scenes

    docs = iter_lines(args.input, args.source, split=args.split, classes=args.classes)
    done = write_scenes(docs, args.out, shard_size=args.shard_size)
    print(f"{done['scenes']} scenes in {len(done['files'])} file(s)", file=sys.stderr)
    return 0


def _annotate(args: argparse.Namespace) -> int:
    from .dataset import annotate

    s = annotate(
        args.scenes,
        args.out,
        targets=args.targets,
        method=args.method,
        model=Model(args.model) if args.model else None,
        threshold=args.threshold,
        frame=args.frame,
        personal=args.personal,
        chunk_size=args.chunk_size,
        resume=args.resume,
        progress=not args.no_progress and sys.stderr.isatty(),
        ray=args.ray,
        workers=args.workers,
    )
    print(
        f"{s.scenes} scenes, {s.rows} rows, {s.errors} bad scenes (see {args.out}/_errors.jsonl), "
        f"{s.chunks} chunks written, {s.skipped_chunks} skipped, "
        f"{s.seconds:.1f} s ({s.scenes_per_second:,.0f} scenes/s)",
        file=sys.stderr,
    )
    return 0


def _convert(args: argparse.Namespace) -> int:
    from .keras import convert_keras

    m = convert_keras(args.rpn, args.rin, args.out)
    print(f"wrote {args.out} (layers {m.layer_sizes})", file=sys.stderr)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        commands = {
            "describe": _describe,
            "draw": _draw,
            "detect": _detect,
            "convert-keras": _convert,
            "train": _train,
            "evaluate-model": _evaluate,
            "eval": _eval,
            "clarify": _clarify,
            "replay": _replay,
            "scenes": _scenes,
            "annotate": _annotate,
        }
        return commands[args.command](args)
    except RefexpError as e:
        print(f"refexp: error: {e}", file=sys.stderr)
        return 2
    except ImportError as e:
        print(f"refexp: error: {e} (install the optional extra that provides it)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
