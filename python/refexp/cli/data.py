"""The commands about datasets: scenes (a dataset as a scene set) and annotate."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import add_speaking, command, model_of, options_of

SCENES = """\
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

ANNOTATE = """\
examples:
  refexp annotate coco-val.jsonl -o coco-val.parquet
  refexp annotate scenes/ -o out.jsonl --targets all --method learned --resume
  refexp annotate scenes/ -o out.parquet --ray auto          # on a Ray cluster

Writes OUT/part-00000.parquet, ... (or .jsonl, by OUT's suffix): one row per described
object with scene_id, image, image_size, object, object_id, label, box, text, form,
relations, reference, unique, lead, method, model; OUT/_errors.jsonl lists bad scenes by file
and line, and OUT/_summary.json the counts (pyarrow and Ray read OUT as one table).
OUT/_run.json records the run (inputs, settings, model, version): --resume refuses to go on
with anything different. Parquet needs the 'annotate' extra, --ray the 'scale' extra.
"""


def add(sub: Any) -> None:
    from ..data.sources import SOURCES

    sc = command(
        sub,
        "scenes",
        "convert a dataset into a scene set (JSON Lines, one scene per line)",
        SCENES,
        run_scenes,
    )
    sc.add_argument("input", help="the dataset: a file or a folder")
    sc.add_argument("--from", dest="source", required=True, choices=list(SOURCES))
    sc.add_argument("-o", "--out", required=True, help="FILE.jsonl, a folder for shards, or -")
    sc.add_argument("--split", default="all", help="for vrd (train/test), vg and 25vrd")
    sc.add_argument("--classes", help="openimages: a MID,name CSV of class names")
    sc.add_argument("--shard-size", type=int, default=100_000, help="scenes per shard")

    an = command(
        sub,
        "annotate",
        "a referring expression for every ambiguous object of a scene set",
        ANNOTATE,
        run_annotate,
    )
    an.add_argument("scenes", help="a .jsonl scene set or a folder of .jsonl shards")
    an.add_argument("-o", "--out", required=True, help="output folder: NAME.parquet or NAME.jsonl")
    an.add_argument("--targets", choices=["ambiguous", "all"], default="ambiguous")
    add_speaking(an)
    an.add_argument("--chunk-size", type=int, default=10_000, help="scenes per output file")
    an.add_argument("--resume", action="store_true", help="skip the chunks already written")
    an.add_argument("--ray", help="Ray cluster address, 'auto', or 'local'")
    an.add_argument("--workers", type=int, help="Ray workers (default: the cluster's CPUs)")
    an.add_argument(
        "--ray-timeout", type=float, default=60.0, help="seconds to reach the Ray cluster"
    )
    an.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_scenes(args: argparse.Namespace) -> int:
    from ..data.sources import iter_lines, write_scenes

    docs = iter_lines(args.input, args.source, split=args.split, classes=args.classes)
    done = write_scenes(docs, args.out, shard_size=args.shard_size)
    print(f"{done['scenes']} scenes in {len(done['files'])} file(s)", file=sys.stderr)
    return 0


def run_annotate(args: argparse.Namespace) -> int:
    from ..data.annotate import annotate

    s = annotate(
        args.scenes,
        args.out,
        targets=args.targets,
        model=model_of(args),
        options=options_of(args),
        chunk_size=args.chunk_size,
        resume=args.resume,
        progress=not args.no_progress and sys.stderr.isatty(),
        ray=args.ray,
        workers=args.workers,
        ray_timeout=args.ray_timeout,
    )
    print(
        f"{s.scenes} scenes, {s.rows} rows, {s.errors} bad scenes (see {args.out}/_errors.jsonl), "
        f"{s.chunks} chunks written, {s.skipped_chunks} skipped, "
        f"{s.seconds:.1f} s ({s.scenes_per_second:,.0f} scenes/s)",
        file=sys.stderr,
    )
    return 0
