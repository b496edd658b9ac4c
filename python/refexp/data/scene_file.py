"""Scene files: a JSON description of one scene for the CLI and for tests.

Schema (``examples/ambiguous_scene.json`` is one)::

    {
      "id": "000000397133",          # optional: the scene's id (string or integer)
      "image": "val2017/0397133.jpg", # optional: where the picture is
      "image_size": [640, 576],      # optional: (width, height) when boxes are pixels
      "box_format": "xyxy",          # optional: "xyxy" (default), "xywh" or "cxcywh"
      "objects": [                   # at least one
        {"label": "cup", "box": [437, 110, 527, 205]},
        ...
      ]
    }

Each object may also carry ``"track"`` (an integer track id, for a stream of frames),
``"depth"`` (its distance from the camera in metres) and ``"id"`` (the source's annotation id,
a string or an integer), each on every object of the scene or on none.

A **stream** (``refexp replay``) is a JSON Lines file: one such scene per line, one line per
frame, in order (``examples/stream.jsonl`` is one). A **scene set** (``refexp scenes``,
``refexp annotate``) is the same, one scene of a dataset per line, each with its ``id``.

The reader is the engine's (``serde_json``), shared by the CLI and ``refexp annotate``.

Unknown top-level or object keys are errors (a typo must not pass silently), except keys
starting with ``_`` (comments, provenance, a detector's ``_score``).

Bounds: only regular files are read; a scene file, and each line of a stream or a scene set,
has at most ``MAX_SCENE_BYTES`` (16 MiB) of UTF-8; errors name the file and the line.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

from .. import _refexp
from ..errors import InputError, SceneFileError

__all__ = [
    "MAX_SCENE_BYTES",
    "SceneFile",
    "decode_line",
    "load_scene",
    "parse_scene",
    "parse_scene_text",
    "raw_lines",
    "read_lines",
]

#: The most bytes a scene's text may have: a scene file, or one line of a stream or scene set.
MAX_SCENE_BYTES: int = _refexp.MAX_SCENE_BYTES


@dataclass(frozen=True)
class SceneFile:
    """A parsed scene file: ``describe(boxes, labels, target, **scene.kwargs())`` style
    inputs."""

    boxes: list[list[float]]
    labels: list[str]
    image_size: tuple[float, float] | None
    box_format: str
    track_ids: list[int] | None = None
    depth: list[float] | None = None
    id: str | None = None
    image: str | None = None
    object_ids: list[str] | None = None

    def kwargs(self) -> dict[str, Any]:
        return {"image_size": self.image_size, "box_format": self.box_format}


def _scene_file(fields: tuple[Any, ...]) -> SceneFile:
    boxes, labels, size, fmt, tracks, depth, id_, image, ids = fields
    return SceneFile([list(b) for b in boxes], labels, size, fmt, tracks, depth, id_, image, ids)


def parse_scene(doc: Any, source: str = "<scene>") -> SceneFile:
    """Validates a decoded JSON document against the schema."""
    try:
        text = json.dumps(doc)
    except (TypeError, ValueError) as e:
        raise SceneFileError(f"{source}: not a JSON document: {e}") from e
    return parse_scene_text(text, source)


def load_scene(path: str | Path) -> SceneFile:
    """Reads and validates a scene file (the engine reads it: a regular file of at most
    ``MAX_SCENE_BYTES``)."""
    return _scene_file(_refexp.read_scene(str(path)))


def parse_scene_text(text: str, source: str = "<scene>") -> SceneFile:
    """Decodes and validates the text of a scene file (the engine's reader, the same that
    ``refexp annotate`` uses on every line)."""
    try:
        return _scene_file(_refexp.parse_scene(text))
    except SceneFileError as e:
        raise SceneFileError(f"{source}: {e}") from None


def raw_lines(f: BinaryIO, limit: int = MAX_SCENE_BYTES) -> Iterator[tuple[bytes | None, int]]:
    """Each line of ``f``: its bytes (None when it has more than ``limit``: it is skipped
    without being held) and its length in the file."""
    while True:
        raw = f.readline(limit + 1)
        if not raw:
            return
        if len(raw) > limit and not raw.endswith(b"\n"):
            size = len(raw)
            while raw and not raw.endswith(b"\n"):
                raw = f.readline(1 << 20)
                size += len(raw)
            yield None, size
        else:
            yield raw, len(raw)


def decode_line(raw: bytes | None, where: str) -> str:
    """A line's text, or an `InputError` that says what is wrong with it at ``where``
    ("file:line")."""
    if raw is None:
        raise InputError(f"{where}: the line has more than {MAX_SCENE_BYTES} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"{where}: the line is not UTF-8 (invalid byte at {e.start})") from None


def regular_file(path: str | Path) -> Path:
    """``path`` when it is a regular file; else an `InputError` that says what it is."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{str(p)!r} is a folder, not a file")
    if not p.exists():
        raise InputError(f"{str(p)!r} does not exist")
    if not p.is_file():
        raise InputError(f"{str(p)!r} is not a regular file")
    return p


def read_lines(path: str | Path) -> Iterator[tuple[int, str]]:
    """The non-blank lines of a JSON Lines file with their numbers (from 1), bounded as the
    module docs say."""
    p = regular_file(path)
    with p.open("rb") as f:
        for number, (raw, _) in enumerate(raw_lines(f), 1):
            text = decode_line(raw, f"{p}:{number}")
            if text.strip():
                yield number, text
