"""Scene files: a JSON description of one scene for the CLI and for tests.

Schema (``examples/ambiguous_scene.json`` is one)::

    {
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
frame, in order (``examples/stream.jsonl`` is one).

Unknown top-level or object keys are errors (a typo must not pass silently), except keys
starting with ``_`` (comments, provenance).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import SceneFileError

__all__ = ["SceneFile", "load_scene", "parse_scene", "parse_scene_text"]

_TOP = {"image_size", "box_format", "objects"}
_OBJ = {"label", "box", "track", "depth"}


@dataclass(frozen=True)
class SceneFile:
    """A parsed scene file: ``describe(**scene.kwargs(), t=...)`` style inputs."""

    boxes: list[list[float]]
    labels: list[str]
    image_size: tuple[float, float] | None
    box_format: str
    track_ids: list[int] | None = None
    depth: list[float] | None = None

    def kwargs(self) -> dict[str, Any]:
        return {"image_size": self.image_size, "box_format": self.box_format}


def _num(v: Any) -> bool:
    """A JSON number that fits a float (huge integers such as 1e400 written out do not)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        float(v)
    except OverflowError:
        return False
    return True


def parse_scene(doc: Any, source: str = "<scene>") -> SceneFile:
    """Validates a decoded JSON document against the schema."""

    def fail(msg: str) -> SceneFileError:
        return SceneFileError(f"{source}: {msg}")

    if not isinstance(doc, dict):
        raise fail("the top level must be a JSON object with an 'objects' list")
    extra = sorted(k for k in doc if k not in _TOP and not str(k).startswith("_"))
    if extra:
        raise fail(f"unknown keys {extra}; allowed: {sorted(_TOP)}")
    objects = doc.get("objects")
    if not isinstance(objects, list) or not objects:
        raise fail("'objects' must be a non-empty list of {'label': str, 'box': [4 numbers]}")
    size = doc.get("image_size")
    image_size: tuple[float, float] | None = None
    if size is not None:
        if not (isinstance(size, list) and len(size) == 2 and all(_num(v) for v in size)):
            raise fail("'image_size' must be [width, height]")
        image_size = (float(size[0]), float(size[1]))
    fmt = doc.get("box_format", "xyxy")
    if fmt not in ("xyxy", "xywh", "cxcywh"):
        raise fail(f"'box_format' must be 'xyxy', 'xywh' or 'cxcywh', got {fmt!r}")
    boxes: list[list[float]] = []
    labels: list[str] = []
    extras: dict[str, list[Any]] = {"track": [], "depth": []}
    for i, o in enumerate(objects):
        if not isinstance(o, dict):
            raise fail(f"objects[{i}] must be an object with 'label' and 'box'")
        extra = sorted(k for k in o if k not in _OBJ and not str(k).startswith("_"))
        if extra:
            raise fail(f"objects[{i}] has unknown keys {extra}")
        label, box = o.get("label"), o.get("box")
        if not isinstance(label, str) or not label.strip():
            raise fail(f"objects[{i}].label must be a non-empty string")
        if not (isinstance(box, list) and len(box) == 4 and all(_num(v) for v in box)):
            raise fail(f"objects[{i}].box must be a list of 4 numbers")
        boxes.append([float(v) for v in box])
        labels.append(label)
        track = o.get("track")
        if track is not None and (isinstance(track, bool) or not isinstance(track, int)):
            raise fail(f"objects[{i}].track must be an integer track id")
        depth = o.get("depth")
        if depth is not None and not _num(depth):
            raise fail(f"objects[{i}].depth must be a number (metres)")
        extras["track"].append(track)
        extras["depth"].append(None if depth is None else float(depth))
    given = {}
    for key, values in extras.items():
        have = [v is not None for v in values]
        if any(have) and not all(have):
            raise fail(f"'{key}' must be given on every object or on none")
        given[key] = values if all(have) else None
    return SceneFile(boxes, labels, image_size, fmt, given["track"], given["depth"])


def load_scene(path: str | Path) -> SceneFile:
    """Reads and validates a scene file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SceneFileError(f"cannot read scene file {str(p)!r}: {e}") from e
    return parse_scene_text(text, str(p))


def parse_scene_text(text: str, source: str = "<scene>") -> SceneFile:
    """Decodes and validates the text of a scene file."""
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, RecursionError, ValueError) as e:
        raise SceneFileError(f"{source}: not valid JSON: {e}") from e
    return parse_scene(doc, source)
