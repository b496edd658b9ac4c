"""The unit of annotation work: a chunk of input lines (`Chunk`, `plan_chunks`), read with
bounds (`read_chunk`), and the `Job` that describes and writes one; the local run
(`refexp.data.annotate`) and the Ray workers (`refexp.data.ray`) share them."""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from .. import _refexp
from .._version import __version__
from ..errors import InputError
from ..model import Model
from ..options import Options
from . import arrow
from .scene_file import decode_line, raw_lines

__all__ = ["BATCH", "DEFAULT_CHUNK", "Chunk", "Job", "inputs", "plan_chunks", "read_chunk"]

DEFAULT_CHUNK = 10_000
#: Lines per engine call.
BATCH = 1024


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


def inputs(path: str | Path) -> list[Path]:
    p = Path(path)
    if p.is_dir():
        files = sorted(p.glob("*.jsonl"))
        if not files:
            raise InputError(f"{p} holds no *.jsonl files")
        return files
    if not p.exists():
        raise InputError(f"{str(p)!r} does not exist")
    if not p.is_file():
        raise InputError(f"{str(p)!r} is not a regular file")
    return [p]


def chunk_size_of(chunk_size: Any) -> int:
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise InputError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    return chunk_size


def plan_chunks(path: str | Path, chunk_size: int = DEFAULT_CHUNK) -> list[Chunk]:
    """The chunks of an input (one pass over its bytes, to find where each chunk starts;
    lines are read with a bound, never whole)."""
    size = chunk_size_of(chunk_size)
    chunks: list[Chunk] = []
    for f in inputs(path):
        offset, line, start, start_line, count = 0, 0, 0, 1, 0
        with f.open("rb") as fh:
            for _, length in raw_lines(fh):
                line += 1
                if count == 0:
                    start, start_line = offset, line
                count += 1
                offset += length
                if count == size:
                    chunks.append(Chunk(len(chunks), str(f), start, start_line, count))
                    count = 0
        if count:
            chunks.append(Chunk(len(chunks), str(f), start, start_line, count))
    return chunks


def read_chunk(chunk: Chunk) -> tuple[list[str], list[int], list[dict[str, Any]]]:
    """The chunk's non-blank lines, their line numbers, and the errors of the lines that
    cannot be read (not UTF-8, or over ``MAX_SCENE_BYTES``)."""
    lines: list[str] = []
    numbers: list[int] = []
    bad: list[dict[str, Any]] = []
    with open(chunk.file, "rb") as f:
        f.seek(chunk.offset)
        for k, (raw, _) in enumerate(raw_lines(f)):
            if k == chunk.count:
                break
            number = chunk.first_line + k
            try:
                text = decode_line(raw, f"line {number}").strip()
            except InputError as e:
                bad.append({"file": chunk.file, "line": number, "error": str(e)})
                continue
            if text:
                lines.append(text)
                numbers.append(number)
    return lines, numbers, bad


class Job:
    """Everything a chunk needs: the model, the options, the output."""

    def __init__(self, model: Model, out: Path, options: Options, targets: str) -> None:
        if out.suffix not in (".parquet", ".jsonl"):
            raise InputError(
                f"the output folder's name must end in .parquet or .jsonl, got {out.name!r}"
            )
        self.kind = out.suffix[1:]
        if self.kind == "parquet":
            arrow.pyarrow()
        if targets not in ("ambiguous", "all"):
            raise InputError(f"targets must be 'ambiguous' or 'all', got {targets!r}")
        self.model, self.out, self.options, self.targets = model, out, options, targets
        self.hash = model.content_hash

    def done(self, chunk: Chunk) -> dict[str, Any] | None:
        meta = self.out / "_chunks" / f"{chunk.name}.json"
        part = self.out / f"{chunk.name}.{self.kind}"
        if part.exists() and meta.exists():
            done: dict[str, Any] = json.loads(meta.read_text(encoding="utf-8"))
            return done
        return None

    def describe(
        self, chunk: Chunk, lines: list[str], numbers: list[int], unread: list[dict[str, Any]]
    ) -> Any:
        """The chunk's rows as Arrow record batches (``BATCH`` lines per engine call, so
        that the engine's intermediate results stay small), its bad scenes, its scenes."""
        batches = []
        bad = list(unread)
        for start in range(0, len(lines), BATCH):
            columns, errors = _refexp.annotate_lines(
                self.model._core, lines[start : start + BATCH], self.options, self.targets
            )
            if self.kind == "parquet":
                batches.append(arrow.record_batch(columns, self.hash))
            else:
                batches.extend(arrow.rows(columns, self.hash))
            bad.extend(
                {"file": chunk.file, "line": numbers[start + k], "error": msg} for k, msg in errors
            )
        bad.sort(key=lambda e: e["line"])
        return batches, bad, len(lines) + len(unread)

    def write(self, chunk: Chunk, described: Any) -> dict[str, Any]:
        batches, bad, scenes = described
        (self.out / "_chunks").mkdir(parents=True, exist_ok=True)
        rows = sum(b.num_rows for b in batches) if self.kind == "parquet" else len(batches)
        meta = {"chunk": asdict(chunk), "scenes": scenes, "rows": rows, "errors": bad}
        (self.out / "_chunks" / f"{chunk.name}.json").write_text(json.dumps(meta), encoding="utf-8")
        part = self.out / f"{chunk.name}.{self.kind}"
        tmp = part.with_name(f".{part.name}.tmp")
        if self.kind == "parquet":
            pa = arrow.pyarrow()
            pa.parquet.write_table(pa.Table.from_batches(batches, schema=arrow.schema()), tmp)
        else:
            with tmp.open("w", encoding="utf-8") as f:
                for row in batches:
                    f.write(json.dumps(row, separators=(",", ":")))
                    f.write("\n")
        os.replace(tmp, part)
        return meta

    def record(self, inputs: list[Path], chunk_size: int) -> dict[str, Any]:
        """What makes this run what it is (see the module docs)."""
        files = []
        for p in inputs:
            st = p.stat()
            files.append({"path": str(p.resolve()), "size": st.st_size, "mtime_ns": st.st_mtime_ns})
        return {
            "refexp": __version__,
            "inputs": files,
            "chunk_size": chunk_size,
            "output": self.kind,
            "options": self.options.to_dict(),
            "targets": self.targets,
            "model": self.hash,
        }
