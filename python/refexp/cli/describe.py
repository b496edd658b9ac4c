"""The commands about one scene: describe, draw, detect and clarify."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..describe import describe, describe_all
from .common import (
    add_detector,
    add_input,
    add_speaking,
    add_target,
    add_view,
    command,
    load_input,
    model_of,
    options_of,
    output_file,
    target_of,
)

DESCRIBE = """\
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
Points and boxes are in the scene's own coordinates (pixels for images). A detector that
reports one object under two classes (boxes overlapping by IoU above 0.7) keeps the higher
score; --keep-overlaps keeps both.

--method: checked (the default: words checked by both listeners; forms "the cup", "the left
cup", "the middle cup", "the big cup", "the second cup from the top", "the cup next to the
book", "the cup between the book and the plate", "the cup to the left of the book"),
learned (the paper) or krreg (the baseline).

--frame facing speaks for a listener facing the camera (left and right, in front of and
behind swap); --personal says positions as "on your left"; --view table reads the image's
vertical axis as depth (a camera looking down at a table: "behind", "the back cup"). A
scene file's per-object "depth" (metres) decides in front of / behind.

JSON output (--json): one object per expression with the keys text, target, target_label,
form, relation, relations, reference, references, reference_label, position, presence,
informativeness, lead, unique, found, method, frame, personal, view, continuity; with --all
a list.
"""

DRAW = """\
examples:
  refexp draw photo.jpg --detector centernet.onnx --label banana --point 540,350 --out out.png
  refexp draw examples/ambiguous_scene.json --target 2 --out out.png

Draws every box with its index and label, the target (green), the references (orange) and,
for a position, the other objects of the target's class (blue), and the expression as a
caption. A scene file without a photo is drawn on a white canvas.
Prints the expression; the picture goes to --out.
"""

DETECT = """\
example:
  refexp detect photo.jpg --detector centernet.onnx > scene.json
  refexp describe scene.json --label cup

Prints the detections as a scene file (image_size, box_format "xyxy", objects with label,
box and _score), which `refexp describe` reads.
"""

CLARIFY = """\
examples:
  refexp clarify examples/ambiguous_scene.json "the banana"
  refexp clarify examples/ambiguous_scene.json "could you hand me the banana on the left?"
  refexp clarify scene.json "the cup next to the book" --frame facing --json

WORDS are what a person says, in the words people use (docs/grammar.md): "the left
banana", "the cups", "the second cup from the left", "the cup next to the laptop", "the
cup between the book and the plate", "the cup nearest to you". Prints the object's index
when the words are clear, else a question that names each candidate by unambiguous words
("Do you mean the left banana or the right banana?"), or says what is missing ("I don't see
a mug. Which object do you mean?"). Exit code 0 when clear, 1 when a question is asked;
no words are an error.
"""


def add(sub: Any) -> None:
    d = command(
        sub, "describe", "describe an object of a scene file or a photo", DESCRIBE, run_describe
    )
    add_input(d)
    add_target(d, allow_all=True)
    add_speaking(d)
    d.add_argument("--json", action="store_true", help="print JSON instead of the sentence")

    w = command(
        sub,
        "draw",
        "draw the expression over the photo (needs Pillow: the viz extra)",
        DRAW,
        run_draw,
    )
    add_input(w)
    add_target(w, allow_all=False)
    add_speaking(w)
    w.add_argument("--out", "-o", required=True, help="output image (.png, .jpg)")

    x = command(
        sub,
        "detect",
        "detect objects in a photo and print them as a scene file",
        DETECT,
        run_detect,
    )
    x.add_argument("image")
    add_detector(x)

    q = command(
        sub,
        "clarify",
        "what a person's words mean, or the question to ask back when they are unclear",
        CLARIFY,
        run_clarify,
    )
    add_input(q)
    q.add_argument("words", help='what the person said, e.g. "the cup left of the book"')
    q.add_argument("--model", help="weights file (default: the bundled model)")
    add_view(q)
    q.add_argument("--json", action="store_true", help="print JSON")


def run_describe(args: argparse.Namespace) -> int:
    _, boxes, labels, kw = load_input(args)
    common: dict[str, Any] = dict(model=model_of(args), options=options_of(args), **kw)
    if args.all:
        exprs = describe_all(boxes, labels, **common)
        if args.json:
            print(json.dumps([e.to_dict() for e in exprs], indent=2))
        else:
            for e in exprs:
                print(f"{e.target}\t{e.text or '(no expression)'}")
        return 0
    e = describe(boxes, labels, target_of(args, boxes, labels), **common)
    if args.json:
        print(json.dumps(e.to_dict(), indent=2))
    elif e.found:
        print(e.text)
    else:
        print(f"{args.method} found no expression for object {e.target}", file=sys.stderr)
        return 1
    return 0


def run_draw(args: argparse.Namespace) -> int:
    from ..research.draw import draw_expression

    out = output_file(args.out)
    image, boxes, labels, kw = load_input(args)
    e = describe(
        boxes,
        labels,
        target_of(args, boxes, labels),
        model=model_of(args),
        options=options_of(args),
        **kw,
    )
    size = kw["image_size"]
    if image is None and size is None:
        # A normalised scene: draw it on a 640 x 480 canvas.
        size = (640.0, 480.0)
        boxes = [[v * s for v, s in zip(b, size * 2)] for b in boxes]
    draw_expression(image, boxes, labels, e, out, image_size=size)
    print(e.text or "(no expression)")
    print(f"wrote {out}", file=sys.stderr)
    return 0


def run_detect(args: argparse.Namespace) -> int:
    from ..detect import detect

    dets = detect(args.image, args.detector, args.score, keep_overlaps=args.keep_overlaps)
    print(json.dumps(dets.to_dict(), indent=2))
    return 0


def run_clarify(args: argparse.Namespace) -> int:
    from ..listen import clarify

    args.keep_overlaps = getattr(args, "keep_overlaps", False)
    _, boxes, labels, kw = load_input(args)
    c = clarify(
        args.words,
        boxes,
        labels,
        model=model_of(args),
        frame=args.frame,
        personal=args.personal,
        view=args.view,
        **kw,
    )
    if args.json:
        r = c.resolution
        doc = {
            "question": c.question,
            "candidates": list(c.candidates),
            "expressions": [e.text for e in c.expressions],
            "referent": r.referent,
            "lead": r.lead,
            "reason": r.reason,
            "understood": r.said,
            "form": r.form,
            "ignored": list(r.ignored),
            "missing": r.missing,
            "suggestion": r.suggestion,
        }
        print(json.dumps(doc, indent=2))
    elif c.question is None:
        print(f"{c.candidates[0]}\t{labels[c.candidates[0]]}")
    else:
        print(c.question)
    return 0 if c.question is None else 1
