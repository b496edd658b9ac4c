"""The ``refexp`` command line. Data goes to stdout, diagnostics to stderr; on error the exit
code is 2 with a one-line message."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from . import describe, describe_all
from .errors import RefexpError
from .model import Model
from .scene_file import load_scene

EPILOG_DESCRIBE = """\
examples:
  refexp describe examples/ambiguous_scene.json --target 2
  refexp describe scene.json --target 0 --method krreg --json
  refexp describe scene.json --all --model dogan2019.safetensors

JSON output (--json): one object per expression with the keys text, target, target_label,
relation, relations, reference, reference_label, presence, informativeness, unique, found,
method; with --all a list of them.
"""

EPILOG_TRAIN = """\
examples:
  refexp train --data ../shared/data/vrd --format vrd --out model.safetensors
  refexp train --data ../shared/data/vrd --cv 10 --peer dogan2019.safetensors --report r.json
  refexp train --data visual_genome/ --format vg --out vg.safetensors
"""

EPILOG_EVAL = """\
example:
  refexp evaluate-model --data ../shared/data/vrd --model a.safetensors --model b.safetensors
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
        help="describe an object of a scene file",
        epilog=EPILOG_DESCRIBE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    d.add_argument("scene", help="scene JSON file (schema: refexp.scene_file)")
    who = d.add_mutually_exclusive_group(required=True)
    who.add_argument("--target", "-t", type=int, help="index of the object to describe")
    who.add_argument("--all", action="store_true", help="describe every object")
    d.add_argument("--method", choices=["learned", "krreg"], default="learned")
    d.add_argument("--model", help="weights file (default: the bundled model)")
    d.add_argument("--threshold", type=float, default=0.5, help="RPN presence threshold T")
    d.add_argument("--json", action="store_true", help="print JSON instead of the sentence")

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
    t.add_argument("--data", required=True, help="dataset folder")
    t.add_argument("--format", choices=["vrd", "vg"], default="vrd")
    t.add_argument("--mapping", help="predicate mapping: vrd, vrd-with-on, vg or a JSON file")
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

    e = sub.add_parser(
        "evaluate-model",
        help="accuracy table of any refexp model on a dataset's test split",
        epilog=EPILOG_EVAL,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    e.add_argument("--data", required=True)
    e.add_argument("--format", choices=["vrd", "vg"], default="vrd")
    e.add_argument("--mapping")
    e.add_argument("--model", required=True, action="append", help="repeatable")
    e.add_argument("--json", action="store_true")
    return p


def _train(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .train.fit import FitConfig
    from .train.pipeline import format_table, run_training

    peer = Model(args.peer) if args.peer else None
    cfg = FitConfig(seed=args.seed, max_epochs=args.max_epochs, input_dropout=args.input_dropout)
    report = run_training(
        Path(args.data),
        args.format,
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

    from .train.data import RELATIONS, load_images
    from .train.pipeline import evaluate_model, test_sets

    images = load_images(Path(args.data), args.format, "test", args.mapping)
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


def _describe(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene)
    model = Model(args.model) if args.model else None
    common = dict(method=args.method, model=model, threshold=args.threshold, **scene.kwargs())
    if args.all:
        exprs = describe_all(scene.boxes, scene.labels, **common)
        if args.json:
            print(json.dumps([e.to_dict() for e in exprs], indent=2))
        else:
            for e in exprs:
                print(f"{e.target}\t{e.text or '(no expression)'}")
        return 0
    e = describe(scene.boxes, scene.labels, args.target, **common)
    if args.json:
        print(json.dumps(e.to_dict(), indent=2))
    elif e.found:
        print(e.text)
    else:
        print(f"{args.method} found no expression for object {e.target}", file=sys.stderr)
        return 1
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
            "convert-keras": _convert,
            "train": _train,
            "evaluate-model": _evaluate,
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
