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
    return p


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
        if args.command == "describe":
            return _describe(args)
        return _convert(args)
    except RefexpError as e:
        print(f"refexp: error: {e}", file=sys.stderr)
        return 2
    except ImportError as e:
        print(f"refexp: error: {e} (install the optional extra that provides it)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
