"""Annotating whole datasets: a referring expression for every (ambiguous) object of every
scene, on one machine or on a Ray cluster.

Input: scene sets, JSON Lines with one scene per line and an ``id`` (``refexp scenes``
makes them from COCO, VRD, Visual Genome, Open Images / 2.5VRD and folders of scene files);
a file, or a folder of ``*.jsonl`` shards (in name order).

Output: a folder of chunked files, ``part-00000.parquet``, ``part-00001.parquet``, ... (or
``.jsonl``, by the output folder's suffix: ``out.parquet/`` or ``out.jsonl/``), one row per
described object, in input order, with the columns of `COLUMNS`. Chunk ``k`` holds the
scenes of input lines ``k * chunk_size`` onwards (chunks do not span input files). Beside
them: ``_errors.jsonl`` (one line per bad scene: file, line, error) and ``_summary.json`` (names
starting with ``_`` are skipped by Parquet readers: ``pyarrow.parquet.read_table(out)`` and
``ray.data.read_parquet(out)`` read the folder as one table).

* Work: each chunk's lines are parsed and described by the engine on refexp's thread pool
  with the GIL released, while a Python thread reads the next chunk and another writes the
  previous one.
* Resumption: a chunk is written to a temporary name and renamed when complete, after its
  errors and counts (``_chunks/part-00000.json``); ``resume=True`` skips the chunks already
  there. The same input, options and model give the same files.
* Bad scenes: reported with their file and line, counted, and skipped; nothing else is lost.
* Ray (``ray=ADDRESS`` or ``"auto"``, or ``"local"`` for a local instance): Ray Data runs the
  same chunks, ``from_items(chunks).map_batches(ChunkAnnotator, concurrency=workers)``, with
  the model loaded once per worker (an actor); each worker writes its chunks' files exactly
  as the local run does, so the outputs are the same files. The input and the output folder
  must be on storage every worker reads and writes (one machine, or a shared file system).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from . import _refexp
from ._refexp import DEFAULT_CHECK_MARGIN, DEFAULT_SIGMA
from .errors import InputError, MissingExtraError
from .model import Model

__all__ = ["COLUMNS", "Chunk", "Summary", "annotate", "plan_chunks"]

#: The output's columns, in order, and their meaning.
COLUMNS = {
    "scene_id": "the scene's id (string)",
    "object": "index of the object in its scene (int32)",
    "label": "its class, in display form (string)",
    "box": "its box as the scene gives it, in the scene's units and box_format (4 x float32)",
    "text": "the referring expression (string)",
    "form": "type, relation, relations or position (string)",
    "relations": "the relation keys said (list of strings)",
    "reference": "index of the (first) reference object, or null (int64)",
    "unique": "whether the method's check passed (bool)",
    "margin": "the soft listener's lead of the words, or null (float32)",
    "method": "checked, learned or krreg (string)",
    "model": "content hash of the speaking model (string)",
}

DEFAULT_CHUNK = 10_000


@dataclass(frozen=True)
class Chunk:
    """A run of input lines: ``count`` lines of ``file`` from byte ``offset`` (line
    ``first_line``, counting from 1)."""

    index: int
    file: str
    offset: int
    first_line: int
    count: int

    @property
    def name(self) -> str:
        return f"part-{self.index:05d}"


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


def _inputs(path: str | Path) -> list[Path]:
    p = Path(path)
    if p.is_dir():
        files = sorted(p.glob("*.jsonl"))
        if not files:
            raise InputError(f"{p} holds no *.jsonl files")
        return files
    if not p.is_file():
        raise InputError(f"{str(p)!r} does not exist")
    return [p]


def plan_chunks(path: str | Path, chunk_size: int = DEFAULT_CHUNK) -> list[Chunk]:
    """The chunks of an input (one pass over its bytes, to find where each chunk starts)."""
    if chunk_size < 1:
        raise InputError(f"chunk_size must be >= 1, got {chunk_size}")
    chunks: list[Chunk] = []
    for f in _inputs(path):
        offset, line, start, start_line, count = 0, 0, 0, 1, 0
        with f.open("rb") as fh:
            for raw in fh:
                line += 1
                if count == 0:
                    start, start_line = offset, line
                count += 1
                offset += len(raw)
                if count == chunk_size:
                    chunks.append(Chunk(len(chunks), str(f), start, start_line, count))
                    count = 0
        if count:
            chunks.append(Chunk(len(chunks), str(f), start, start_line, count))
    return chunks


def _read(chunk: Chunk) -> tuple[list[str], list[int]]:
    """The chunk's non-blank lines and their line numbers."""
    lines: list[str] = []
    numbers: list[int] = []
    with open(chunk.file, "rb") as f:
        f.seek(chunk.offset)
        for k in range(chunk.count):
            raw = f.readline()
            text = raw.decode("utf-8", errors="replace").strip()
            if text:
                lines.append(text)
                numbers.append(chunk.first_line + k)
    return lines, numbers


class _Job:
    """Everything a chunk needs: the model, the settings, the output."""

    def __init__(
        self,
        model: Model,
        out: Path,
        say: tuple[str, float, float, float, str, bool],
        targets: str,
    ) -> None:
        if out.suffix not in (".parquet", ".jsonl"):
            raise InputError(
                f"the output folder's name must end in .parquet or .jsonl, got {out.name!r}"
            )
        self.kind = out.suffix[1:]
        if self.kind == "parquet":
            _pyarrow()
        if targets not in ("ambiguous", "all"):
            raise InputError(f"targets must be 'ambiguous' or 'all', got {targets!r}")
        self.model, self.out, self.say, self.targets = model, out, say, targets
        self.hash = model.content_hash

    def done(self, chunk: Chunk) -> dict[str, Any] | None:
        meta = self.out / "_chunks" / f"{chunk.name}.json"
        part = self.out / f"{chunk.name}.{self.kind}"
        if part.exists() and meta.exists():
            done: dict[str, Any] = json.loads(meta.read_text(encoding="utf-8"))
            return done
        return None

    def describe(self, chunk: Chunk, lines: list[str], numbers: list[int]) -> Any:
        """The chunk's rows as Arrow record batches (``BATCH`` lines per engine call, so
        that the engine's intermediate results stay small), its bad scenes, its scenes."""
        batches = []
        bad: list[dict[str, Any]] = []
        for start in range(0, len(lines), BATCH):
            columns, errors = _refexp.annotate_lines(
                self.model._core, lines[start : start + BATCH], self.say, self.targets
            )
            if self.kind == "parquet":
                batches.append(_record_batch(columns, self.hash))
            else:
                batches.extend(_rows(columns, self.hash))
            bad.extend(
                {"file": chunk.file, "line": numbers[start + k], "error": msg} for k, msg in errors
            )
        return batches, bad, len(lines)

    def write(self, chunk: Chunk, described: Any) -> dict[str, Any]:
        batches, bad, scenes = described
        (self.out / "_chunks").mkdir(parents=True, exist_ok=True)
        rows = sum(b.num_rows for b in batches) if self.kind == "parquet" else len(batches)
        meta = {"chunk": asdict(chunk), "scenes": scenes, "rows": rows, "errors": bad}
        (self.out / "_chunks" / f"{chunk.name}.json").write_text(json.dumps(meta), encoding="utf-8")
        part = self.out / f"{chunk.name}.{self.kind}"
        tmp = part.with_name(f".{part.name}.tmp")
        if self.kind == "parquet":
            pa = _pyarrow()
            pa.parquet.write_table(pa.Table.from_batches(batches, schema=_schema()), tmp)
        else:
            with tmp.open("w", encoding="utf-8") as f:
                for row in batches:
                    f.write(json.dumps(row, separators=(",", ":")))
                    f.write("\n")
        os.replace(tmp, part)
        return meta


#: Lines per engine call.
BATCH = 1024


def _pyarrow() -> Any:
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError as e:
        raise MissingExtraError("annotating a dataset", "annotate") from e
    return pyarrow


def _schema() -> Any:
    pa = _pyarrow()
    return pa.schema(
        [
            ("scene_id", pa.string()),
            ("object", pa.int32()),
            ("label", pa.string()),
            ("box", pa.list_(pa.float32(), 4)),
            ("text", pa.string()),
            ("form", pa.string()),
            ("relations", pa.list_(pa.string())),
            ("reference", pa.int64()),
            ("unique", pa.bool_()),
            ("margin", pa.float32()),
            ("method", pa.string()),
            ("model", pa.string()),
        ]
    )


def _strings(column: tuple[bytes, Any]) -> list[str]:
    data, offsets = column
    bounds = offsets.tolist()
    return [data[a:b].decode("utf-8") for a, b in zip(bounds, bounds[1:])]


def _rows(c: dict[str, Any], model_hash: str) -> list[dict[str, Any]]:
    """The engine's column buffers as row dicts (JSONL output, without pyarrow)."""
    ids, labels, texts, forms = (_strings(c[k]) for k in ("scene_id", "label", "text", "form"))
    values, bounds = _strings(c["relation_values"]), c["relation_offsets"].tolist()
    rows = []
    for k in range(c["rows"]):
        ref, margin = int(c["reference"][k]), float(c["margin"][k])
        rows.append(
            {
                "scene_id": ids[k],
                "object": int(c["object"][k]),
                "label": labels[k],
                "box": [float(v) for v in c["box"][k]],
                "text": texts[k],
                "form": forms[k],
                "relations": values[bounds[k] : bounds[k + 1]],
                "reference": None if ref < 0 else ref,
                "unique": bool(c["unique"][k]),
                "margin": None if margin != margin else margin,
                "method": c["method"],
                "model": model_hash,
            }
        )
    return rows


def _record_batch(c: dict[str, Any], model_hash: str) -> Any:
    """The engine's column buffers as an Arrow record batch (no copy of the strings)."""
    import numpy as np

    pa = _pyarrow()
    n = c["rows"]

    def strings(key: str) -> Any:
        data, offsets = c[key]
        return pa.StringArray.from_buffers(
            len(offsets) - 1, pa.py_buffer(offsets), pa.py_buffer(data)
        )

    reference = c["reference"]
    margin = c["margin"]
    arrays = [
        strings("scene_id"),
        pa.array(c["object"], pa.int32()),
        strings("label"),
        pa.FixedSizeListArray.from_arrays(pa.array(c["box"].reshape(-1), pa.float32()), 4),
        strings("text"),
        strings("form"),
        pa.ListArray.from_arrays(
            pa.array(c["relation_offsets"], pa.int32()), strings("relation_values")
        ),
        pa.array(reference, pa.int64(), mask=reference < 0),
        pa.array(c["unique"], pa.bool_()),
        pa.array(margin, pa.float32(), mask=np.isnan(margin)),
        pa.array([c["method"]] * n, pa.string()),
        pa.array([model_hash] * n, pa.string()),
    ]
    return pa.RecordBatch.from_arrays(arrays, schema=_schema())


def _finish(job: _Job, metas: list[dict[str, Any]], summary: Summary) -> Summary:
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
    method: str = "checked",
    model: Model | None = None,
    threshold: float = 0.5,
    sigma: float = DEFAULT_SIGMA,
    margin: float = DEFAULT_CHECK_MARGIN,
    frame: str = "camera",
    personal: bool = False,
    chunk_size: int = DEFAULT_CHUNK,
    resume: bool = False,
    progress: bool = False,
    ray: str | None = None,
    workers: int | None = None,
) -> Summary:
    """Annotate a scene set (see the module docs); returns the `Summary`.

    Args:
        scenes: a ``.jsonl`` scene set, or a folder of ``*.jsonl`` shards.
        out: the output folder; its suffix picks the files: ``.parquet`` or ``.jsonl``.
        targets: ``"ambiguous"`` (objects whose class appears more than once in the scene)
            or ``"all"``.
        method, model, threshold, sigma, margin, frame, personal: as for `refexp.describe`.
        chunk_size: scenes per output file.
        resume: skip the chunks already written.
        progress: a progress bar (tqdm) with scenes per second.
        ray: run on Ray: a cluster address, ``"auto"``, or ``"local"`` for a local instance
            (the ``scale`` extra).
        workers: Ray workers (default: the cluster's CPUs).
    """
    started = time.perf_counter()
    job = _Job(
        model if model is not None else Model.default(),
        Path(out),
        (method, threshold, sigma, margin, frame, personal),
        targets,
    )
    # Check the settings once, before any work (the engine raises on bad ones).
    _refexp.annotate_lines(job.model._core, [], job.say, job.targets)
    chunks = plan_chunks(scenes, chunk_size)
    if job.out.exists() and not job.out.is_dir():
        raise InputError(f"{str(job.out)!r} is a file; the output is a folder of chunked files")
    job.out.mkdir(parents=True, exist_ok=True)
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
        metas.extend(_run_ray(job, todo, ray, workers, bar))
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


def _run_local(job: _Job, todo: list[Chunk], bar: Any) -> Iterator[dict[str, Any]]:
    """Reads chunk k+1 and writes chunk k-1 on threads while chunk k is described."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        reading: Future[tuple[list[str], list[int]]] | None = (
            pool.submit(_read, todo[0]) if todo else None
        )
        writing: Future[dict[str, Any]] | None = None
        for k, chunk in enumerate(todo):
            assert reading is not None
            lines, numbers = reading.result()
            reading = pool.submit(_read, todo[k + 1]) if k + 1 < len(todo) else None
            described = job.describe(chunk, lines, numbers)
            if writing is not None:
                yield writing.result()
            writing = pool.submit(job.write, chunk, described)
            if bar is not None:
                bar.update(chunk.count)
        if writing is not None:
            yield writing.result()


class ChunkAnnotator:
    """A Ray worker: loads the model once, then annotates and writes whole chunks."""

    def __init__(self, model_bytes: bytes, out: str, say: Any, targets: str) -> None:
        # One core per worker: Ray spreads the workers.
        _refexp.set_parallel(False)
        self.job = _Job(Model.from_bytes(model_bytes), Path(out), tuple(say), targets)

    def __call__(self, batch: dict[str, Any]) -> dict[str, Any]:
        metas = []
        for k in range(len(batch["index"])):
            chunk = Chunk(
                int(batch["index"][k]),
                str(batch["file"][k]),
                int(batch["offset"][k]),
                int(batch["first_line"][k]),
                int(batch["count"][k]),
            )
            lines, numbers = _read(chunk)
            metas.append(
                json.dumps(self.job.write(chunk, self.job.describe(chunk, lines, numbers)))
            )
        return {"meta": metas}


def _run_ray(
    job: _Job, todo: list[Chunk], address: str, workers: int | None, bar: Any
) -> list[dict[str, Any]]:
    try:
        import ray
        import ray.data
    except ImportError as e:
        raise MissingExtraError("annotating on Ray", "scale") from e
    if not ray.is_initialized():
        ray.init(address=None if address == "local" else address, log_to_driver=False)
    if not todo:
        return []
    n = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    ds = ray.data.from_items([asdict(c) for c in todo])
    done = ds.map_batches(
        ChunkAnnotator,
        fn_constructor_kwargs={
            "model_bytes": job.model.to_bytes(),
            "out": str(job.out.resolve()),
            "say": list(job.say),
            "targets": job.targets,
        },
        batch_size=1,
        concurrency=min(n, len(todo)),
        num_cpus=1,
    )
    metas = []
    for row in done.iter_rows():
        meta = json.loads(row["meta"])
        metas.append(meta)
        if bar is not None:
            bar.update(meta["chunk"]["count"])
    return metas
