"""What the commands share: the option groups (the scene input, the target, the speaking
settings, the listener's view), loading a scene file or a photo, and the output checks."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from .._convert import to_xyxy
from .._refexp import DEFAULT_THRESHOLD
from ..describe import FRAMES, METHODS
from ..errors import InputError
from ..model import Model
from ..options import Options

__all__ = [
    "Help",
    "add_detector",
    "add_input",
    "add_speaking",
    "add_target",
    "add_view",
    "command",
    "load_input",
    "model_of",
    "options_of",
    "output_file",
    "target_of",
]


class Help(argparse.RawDescriptionHelpFormatter):
    """Epilogs as written (examples keep their lines)."""


def command(sub: Any, name: str, summary: str, epilog: str, run: Any) -> argparse.ArgumentParser:
    """A subcommand: its one-line help, its epilog of examples, and what runs it."""
    p: argparse.ArgumentParser = sub.add_parser(
        name, help=summary, epilog=epilog, formatter_class=Help
    )
    p.set_defaults(run=run)
    return p


def add_speaking(p: argparse.ArgumentParser, threshold: bool = True) -> None:
    """--method, --model (and --threshold), then the view (--frame, --personal, --view)."""
    p.add_argument("--method", choices=list(METHODS), default=METHODS[0])
    p.add_argument("--model", help="weights file (default: the bundled model)")
    if threshold:
        p.add_argument(
            "--threshold", type=float, default=DEFAULT_THRESHOLD, help="RPN presence threshold T"
        )
    add_view(p)


def add_view(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--frame",
        choices=list(FRAMES),
        default="camera",
        help="camera (image-left is left) or facing (a listener facing the camera)",
    )
    p.add_argument("--personal", action="store_true", help='positions say "on your left"')
    p.add_argument(
        "--view",
        choices=["image", "table"],
        default="image",
        help='image (up is "on top of") or table (a camera looking down at a table: up is '
        '"behind", and the top of the image is the back)',
    )


def add_input(p: argparse.ArgumentParser) -> None:
    """The scene file or photo, and the detector for a photo."""
    p.add_argument("input", help="scene file (.json, schema: refexp.data.scene_file) or an image")
    add_detector(p)


def add_detector(p: argparse.ArgumentParser) -> None:
    """--detector, --score and --keep-overlaps."""
    p.add_argument("--detector", help="for images: PATH.onnx or 'maskrcnn' ($REFEXP_DETECTOR)")
    p.add_argument("--score", type=score, default=None, help="detector score threshold (0.3)")
    p.add_argument(
        "--keep-overlaps",
        action="store_true",
        help="keep detections of one object under two classes (default: the higher score "
        "wins above refexp.detect.OVERLAP_IOU)",
    )


def add_target(p: argparse.ArgumentParser, allow_all: bool) -> None:
    """--target, --label (with --point), --point alone, --box, or --all."""
    who = p.add_mutually_exclusive_group()
    who.add_argument("--target", "-t", type=int, help="index of the object to describe")
    who.add_argument("--label", "-l", help="class name of the object (with --point if several)")
    who.add_argument("--box", type=numbers(4), help="X1,Y1,X2,Y2: the object overlapping it most")
    if allow_all:
        who.add_argument("--all", action="store_true", help="describe every object")
    p.add_argument("--point", type=numbers(2), help="X,Y: the smallest object containing it")


def score(text: str) -> float:
    """A detector score threshold in [0, 1]."""
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"the score threshold must be in [0, 1], got {text!r}")
    return v


def numbers(count: int) -> Any:
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        if len(values) != count:
            raise argparse.ArgumentTypeError(f"expected {count} comma-separated numbers")
        return values

    return parse


def model_of(args: argparse.Namespace) -> Model | None:
    return Model(args.model) if getattr(args, "model", None) else None


def options_of(args: argparse.Namespace) -> Options:
    """The speaking settings the command line gave."""
    given = {
        k: getattr(args, k)
        for k in ("method", "threshold", "frame", "personal", "view")
        if getattr(args, k, None) is not None
    }
    return Options(**given)


def load_input(
    args: argparse.Namespace,
) -> tuple[Any, list[list[float]], list[str], dict[str, Any]]:
    """(image or None, xyxy boxes in the input's frame, labels, the scene's keywords)."""
    path = Path(args.input)
    if str(path).lower().endswith(".json") or path.is_dir():
        from ..data.scene_file import load_scene

        scene = load_scene(path)
        boxes = to_xyxy(scene.boxes, scene.box_format).tolist()
        kw = {"image_size": scene.image_size, "box_format": "xyxy", "depth": scene.depth}
        return None, boxes, scene.labels, kw
    from ..detect import detect, load_image

    image = load_image(args.input)
    dets = detect(image, args.detector, args.score, keep_overlaps=args.keep_overlaps)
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


def target_of(args: argparse.Namespace, boxes: list[list[float]], labels: list[str]) -> int:
    from .targets import select_target

    if args.target is None and args.label is None and args.box is None and args.point is None:
        raise InputError("say which object: --target N, --label L, --point X,Y or --box ...")
    return select_target(
        boxes, labels, index=args.target, label=args.label, point=args.point, box=args.box
    )


def output_file(path: str) -> Path:
    """An output file's path: not a folder, and in a folder that exists (nothing is created
    silently)."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"--out {path!r} is a folder; give a file name (e.g. out.png)")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"--out {path!r}: the folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(f"--out {path!r}: the folder {str(parent)!r} is not writable")
    return p
