"""Annotating whole datasets: a referring expression for every (ambiguous) object of every
scene, on one machine or on a Ray cluster.

Input: scene sets, JSON Lines with one scene per line and an ``id`` (``refexp scenes``
makes them from COCO, VRD, Visual Genome, Open Images / 2.5VRD and folders of scene files);
a file, or a folder of ``*.jsonl`` shards (in name order).

Output: a folder of chunked files, ``part-00000.parquet``, ``part-00001.parquet``, ... (or
``.jsonl``, by the output folder's suffix: ``out.parquet/`` or ``out.jsonl/``), one row per
described object, in input order, with the columns of `COLUMNS`. Chunk ``k`` holds the
scenes of input lines ``k * chunk_size`` onwards (chunks do not span input files). Beside
them: ``_errors.jsonl`` (one line per bad scene: file, line, error), ``_summary.json`` and
``_run.json`` (names starting with ``_`` are skipped by Parquet readers:
``pyarrow.parquet.read_table(out)`` and ``ray.data.read_parquet(out)`` read the folder as one
table). The columns join each row back to its source: the scene's ``id``, ``image`` and
``image_size``, and each object's ``object_id`` where the source has them.

* Work: each chunk's lines are parsed and described by the engine on refexp's thread pool
  with the GIL released, while a Python thread reads the next chunk and another writes the
  previous one.
* The run's record: ``_run.json``, written before the first part, holds what makes the run
  what it is: the input files (path, size, modification time), the chunk size, the options,
  the targets, the model's content hash and refexp's version. ``resume=True`` goes on only
  when all of these are the same, and skips the chunks already there; anything different is
  an `InputError` that names each difference. A run without ``resume`` starts afresh: it
  removes the parts and records of an earlier run in the folder (and nothing else).
* Resumption: a chunk is written to a temporary name and renamed when complete, after its
  errors and counts (``_chunks/part-00000.json``). The same input, options and model give the
  same files.
* Bad scenes: reported with their file and line, counted, and skipped; nothing else is lost.
  A line that is not UTF-8 or longer than ``MAX_SCENE_BYTES`` is a bad scene too.
* Ray (``ray=ADDRESS`` or ``"auto"``, or ``"local"`` for a new local instance): the same
  chunks on Ray Data (`refexp.data.ray`), each worker writing its chunks' files exactly as
  the local run does, so the outputs are the same files. The input and the output folder
  must be on storage every worker reads and writes (one machine, or a shared file system).
  A cluster that does not answer within ``ray_timeout`` seconds (60) is an `InputError`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import _refexp
from ..errors import InputError, MissingExtraError
from ..model import Model
from ..options import Options, split
from .arrow import COLUMNS
from .chunks import DEFAULT_CHUNK, Chunk, Job, chunk_size_of, inputs, plan_chunks, read_chunk

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from ..options import Settings

__all__ = ["COLUMNS", "Chunk", "Summary", "annotate", "plan_chunks"]

#: The run's record.
RUN_FILE = "_run.json"


@dataclass
class Summary:
    """What a run did: scenes read, rows written, bad scenes, chunks (written now and skipped
    by ``resume``), seconds and scenes per second."""

    scenes: int = 0
    rows: int = 0
    errors: int = 0
    chunks: int = 0
    skipped_chunks: int = 0
    seconds: float = 0.0
    files: list[str] = field(default_factory=list)

    @property
    def scenes_per_second(self) -> float:
        return self.scenes / self.seconds if self.seconds > 0 else 0.0


def _differences(then: Any, now: Any, where: str = "") -> list[str]:
    """What differs between two records, one line per difference."""
    if isinstance(then, dict) and isinstance(now, dict):
        out: list[str] = []
        for k in sorted(set(then) | set(now)):
            out += _differences(then.get(k), now.get(k), f"{where}.{k}" if where else k)
        return out
    if then != now:
        return [f"{where}: {json.dumps(then)} then, {json.dumps(now)} now"]
    return []


def _prepare(job: Job, record: dict[str, Any], resume: bool) -> None:
    """The output folder, ready: the run's record checked (``resume``) or written afresh."""
    out = job.out
    if out.exists() and not out.is_dir():
        raise InputError(f"{str(out)!r} is a file; the output is a folder of chunked files")
    out.mkdir(parents=True, exist_ok=True)
    run = out / RUN_FILE
    if resume and run.exists():
        then = json.loads(run.read_text(encoding="utf-8"))
        diff = _differences(then, record)
        if diff:
            raise InputError(
                f"cannot resume into {str(out)!r}: the run differs from the one recorded in "
                f"{RUN_FILE} ({'; '.join(diff)}); run without resume to start afresh"
            )
        return
    if resume and any(out.glob("part-*")):
        raise InputError(
            f"cannot resume into {str(out)!r}: it has parts but no {RUN_FILE} saying how they "
            "were made; run without resume to start afresh"
        )
    for old in [*out.glob("part-*"), *out.glob(".part-*.tmp"), *out.glob("_chunks/part-*.json")]:
        old.unlink()
    for name in ("_errors.jsonl", "_summary.json", RUN_FILE):
        (out / name).unlink(missing_ok=True)
    run.write_text(json.dumps(record, indent=2), encoding="utf-8")


def _finish(job: Job, metas: list[dict[str, Any]], summary: Summary) -> Summary:
    """Counts, the merged errors file and the summary file."""
    metas.sort(key=lambda m: m["chunk"]["index"])
    with (job.out / "_errors.jsonl").open("w", encoding="utf-8") as f:
        for m in metas:
            for e in m["errors"]:
                f.write(json.dumps(e) + "\n")
    summary.scenes = sum(m["scenes"] for m in metas)
    summary.rows = sum(m["rows"] for m in metas)
    summary.errors = sum(len(m["errors"]) for m in metas)
    summary.files = [str(job.out / f"part-{m['chunk']['index']:05d}.{job.kind}") for m in metas]
    doc = {k: v for k, v in asdict(summary).items() if k != "files"}
    doc.update(model=job.hash, scenes_per_second=summary.scenes_per_second)
    (job.out / "_summary.json").write_text(json.dumps(doc, indent=2), encoding="utf-8")
    return summary


def annotate(
    scenes: str | Path,
    out: str | Path,
    *,
    targets: str = "ambiguous",
    model: Model | None = None,
    options: Options | None = None,
    chunk_size: int = DEFAULT_CHUNK,
    resume: bool = False,
    progress: bool = False,
    ray: str | None = None,
    workers: int | None = None,
    ray_timeout: float = 60.0,
    **settings: Unpack[Settings],
) -> Summary:
    """Annotate a scene set (see the module docs); returns the `Summary`.

    Args:
        scenes: a ``.jsonl`` scene set, or a folder of ``*.jsonl`` shards.
        out: the output folder; its suffix picks the files: ``.parquet`` or ``.jsonl``.
        targets: ``"ambiguous"`` (objects whose class appears more than once in the scene)
            or ``"all"``.
        model, options and the settings (``method``, ``threshold``, ...): as for
            `refexp.describe`.
        chunk_size: scenes per output file.
        resume: go on with an interrupted run of the same input and settings.
        progress: a progress bar (tqdm) with scenes per second.
        ray: run on Ray: a cluster address, ``"auto"``, or ``"local"`` for a new local
            instance (the ``scale`` extra); ``ray_timeout``: seconds to reach it.
        workers: Ray workers (default: the cluster's CPUs).
    """
    started = time.perf_counter()
    opts, _ = split(settings, options, "annotate", scene=False)
    size = chunk_size_of(chunk_size)
    job = Job(model if model is not None else Model.default(), Path(out), opts, targets)
    # Check the settings once, before any work (the engine raises on bad ones).
    _refexp.annotate_lines(job.model._core, [], job.options, job.targets)
    chunks = plan_chunks(scenes, size)
    _prepare(job, job.record(inputs(scenes), size), resume)
    summary = Summary()
    metas: list[dict[str, Any]] = []
    todo: list[Chunk] = []
    for c in chunks:
        meta = job.done(c) if resume else None
        if meta is None:
            todo.append(c)
        else:
            metas.append(meta)
            summary.skipped_chunks += 1
    bar = _bar(progress, sum(c.count for c in chunks), sum(m["scenes"] for m in metas))
    if ray is None:
        metas.extend(_run_local(job, todo, bar))
    else:
        from . import ray as on_ray

        metas.extend(on_ray.run(job, todo, ray, workers, bar, ray_timeout))
    if bar is not None:
        bar.close()
    summary.chunks = len(todo)
    summary.seconds = time.perf_counter() - started
    return _finish(job, metas, summary)


def _bar(on: bool, total: int, initial: int) -> Any:
    if not on:
        return None
    try:
        from tqdm import tqdm
    except ImportError as e:
        raise MissingExtraError("the progress bar", "annotate") from e
    return tqdm(total=total, initial=initial, unit="scene", unit_scale=True, smoothing=0.1)


def _run_local(job: Job, todo: list[Chunk], bar: Any) -> Iterator[dict[str, Any]]:
    """Reads chunk k+1 and writes chunk k-1 on threads while chunk k is described."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        reading: Future[tuple[list[str], list[int], list[dict[str, Any]]]] | None = (
            pool.submit(read_chunk, todo[0]) if todo else None
        )
        writing: Future[dict[str, Any]] | None = None
        for k, chunk in enumerate(todo):
            assert reading is not None
            lines, numbers, unread = reading.result()
            reading = pool.submit(read_chunk, todo[k + 1]) if k + 1 < len(todo) else None
            described = job.describe(chunk, lines, numbers, unread)
            if writing is not None:
                yield writing.result()
            writing = pool.submit(job.write, chunk, described)
            if bar is not None:
                bar.update(chunk.count)
        if writing is not None:
            yield writing.result()
