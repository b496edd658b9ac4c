"""The research commands: train, eval, evaluate-model and convert-keras."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..errors import InputError
from ..model import Model
from .common import command

TRAIN = """\
examples:
  refexp train --data ../shared/data/vrd --format vrd --out model.safetensors
  refexp train --data ../shared/data/vrd --data ../shared/data/25vrd --rpn-output sigmoid \\
      --mirror --cv 0 --out model.safetensors
  refexp train --data ../shared/data/vrd --cv 10 --peer dogan2019.safetensors --report r.json
  refexp train --data visual_genome/ --format vg --out vg.safetensors
"""

EVALUATE_MODEL = """\
examples:
  refexp evaluate-model --data ../shared/data/vrd --model a.safetensors --model b.safetensors
  refexp evaluate-model --data ../shared/data/25vrd --model a.safetensors
"""

EVAL = """\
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

CONVERT = """\
example:
  refexp convert-keras RPN.hdf5 RIN.hdf5 -o dogan2019.safetensors
"""


def add(sub: Any) -> None:
    c = command(
        sub,
        "convert-keras",
        "convert the paper authors' Keras RPN/RIN into a refexp weights file",
        CONVERT,
        run_convert,
    )
    c.add_argument("rpn", help="RPN.hdf5")
    c.add_argument("rin", help="RIN.hdf5")
    c.add_argument("-o", "--out", required=True, help="output .safetensors file")
    t = command(
        sub,
        "train",
        "train RPN and RIN on relation annotations (needs the train extra)",
        TRAIN,
        run_train,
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
        help="dropout on RPN's inputs (the paper: 0.2; see docs/training.md)",
    )

    v = command(
        sub,
        "eval",
        "benchmark the methods with simulated listeners on annotated scenes",
        EVAL,
        run_eval,
    )
    v.add_argument("--data", required=True, help="dataset folder (VRD or Visual Genome)")
    v.add_argument("--format", choices=["vrd", "vg"], default="vrd")
    v.add_argument(
        "--split", default="test", help="train, test (default) or all (VG: by image-id hash)"
    )
    v.add_argument("--mapping", help="predicate mapping (default: the format's)")
    v.add_argument(
        "--methods", help="comma-separated (default: checked, learned, krreg, nearest, random)"
    )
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
    v.add_argument("--sigma", type=float, default=0.3, help="soft listener distance scale")
    for flags, dest, default, what in (
        (("--min-lead", "--check-margin"), "check_margin", None,
         "the lead the checked speaker requires (default: refexp.DEFAULT_MIN_LEAD)"),
        (("--listen-lead", "--margin"), "margin", 0.1,
         "the lead the listeners need for a clear answer"),
    ):  # fmt: skip
        v.add_argument(*flags, dest=dest, type=float, default=default, help=what)
    v.add_argument("--bootstrap", type=int, default=1000, help="bootstrap resamples (CIs)")
    v.add_argument("--limit", type=int, help="only the first N scenes")
    v.add_argument("--json", help="write the full report here")
    v.add_argument("--plot", help="write the bar chart here (PNG; needs matplotlib)")
    v.add_argument("--markdown", help="write the tables as Markdown (as in docs/evaluation.md)")
    v.add_argument("--dump", help="write one JSON line per target here")

    e = command(
        sub,
        "evaluate-model",
        "accuracy table of any refexp model on a dataset's test split",
        EVALUATE_MODEL,
        run_evaluate_model,
    )
    e.add_argument("--data", required=True)
    e.add_argument("--format", choices=["vrd", "vg", "25vrd"], help="default: detected")
    e.add_argument("--mapping")
    e.add_argument("--model", required=True, action="append", help="repeatable")
    e.add_argument("--json", action="store_true")


def run_train(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..research.train.fit import FitConfig
    from ..research.train.pipeline import format_table, run_training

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


def run_evaluate_model(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..data.annotations import RELATIONS, detect_format, load_images
    from ..research.train.pipeline import depth_metrics, evaluate_model, test_sets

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


def _authors_model(path: str) -> Model:
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        from ..research.keras import convert_keras

        return convert_keras(p / "RPN.hdf5", p / "RIN.hdf5")
    return Model(p)


def run_eval(args: argparse.Namespace) -> int:
    from ..data.annotations import load_images
    from ..research import evaluate as ev

    methods = args.methods or ",".join(ev.METHODS)
    wanted = [m.strip() for m in methods.split(",") if m.strip()]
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


def run_convert(args: argparse.Namespace) -> int:
    from ..research.keras import convert_keras

    m = convert_keras(args.rpn, args.rin, args.out)
    print(f"wrote {args.out} (layers {m.layer_sizes})", file=sys.stderr)
    return 0
