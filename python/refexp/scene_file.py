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

Each object may also carry ``"track"`` (an integer track id, for a stream of frames) and
``"depth"`` (its distance from the camera in metres), on every object of the scene or on none.

A **stream** (``refexp replay``) is a JSON Lines file: one such scene per line, one line per
frame, in order (``examples/stream.jsonl`` is one). A **scene set** (``refexp scenes``,
``refexp annotate``) is the same, one scene of a dataset per line, each with its ``id``.

The reader is the engine's (``serde_json``), shared by the CLI and ``refexp annotate``.

Unknown top-level or object keys are errors (a typo must not pass silently), except keys
starting with ``_`` (comments, provenance).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import _refexp
from .errors import SceneFileError

__all__ = ["SceneFile", "load_scene", "parse_scene", "parse_scene_text"]


@dataclass(frozen=True)
class SceneFile:
    """A parsed scene file: ``describe(**scene.kwargs(), t=...)`` style inputs."""

    boxes: list[list[float]]
    labels: list[str]
    image_size: tuple[float, float] | None
    box_format: str
    track_ids: list[int] | None = None
    depth: list[float] | None = None
    id: str | None = None
    image: str | None = None

    def kwargs(self) -> dict[str, Any]:
        return {"image_size": self.image_size, "box_format": self.box_format}


def parse_scene(doc: Any, source: str = "<scene>") -> SceneFile:
    """Validates a decoded JSON document against the schema."""
    try:
        text = json.dumps(doc)
    except (TypeError, ValueError) as e:
        raise SceneFileError(f"{source}: not a JSON document: {e}") from e
    return parse_scene_text(text, source)


def load_scene(path: str | Path) -> SceneFile:
    """Reads and validates a scene file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SceneFileError(f"cannot read scene file {str(p)!r}: {e}") from e
    return parse_scene_text(text, str(p))


def parse_scene_text(text: str, source: str = "<scene>") -> SceneFile:
    """Decodes and validates the text of a scene file (the engine's reader, the same that
    ``refexp annotate`` uses on every line)."""
    try:
        boxes, labels, size, fmt, tracks, depth, id_, image = _refexp.parse_scene(text)
    except SceneFileError as e:
        raise SceneFileError(f"{source}: {e}") from None
    return SceneFile([list(b) for b in boxes], labels, size, fmt, tracks, depth, id_, image)
