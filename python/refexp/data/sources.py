"""Datasets as streams of scenes: one scene file per line (JSON Lines), each with its ``id``.

`iter_scenes` reads a dataset and yields scene documents (dicts of the scene-file schema,
``refexp.scene_file``, plus ``id`` and, where known, ``image``); `write_scenes` writes them as
JSON Lines, in one file or in shards. ``refexp scenes`` is the command-line form.

Sources (``source=``):

* ``coco``: a COCO instances JSON, read by the engine's one COCO reader (the same that
  `refexp.detect.from_coco` uses): deserialised from a buffered reader straight into compact
  records (serde), so the document is never held in memory; what is kept is what the format
  forces, since annotations are not grouped by image: per annotation its image, class, box,
  id and score (about 64 bytes). Boxes are COCO's pixel ``xywh``; each object keeps its
  annotation ``id``, each scene its ``image`` (file name) and ``image_size``. One rule: crowd
  annotations (``iscrowd``) and images without any annotation are left out, and a
  ``category_id`` that ``categories`` does not list is an error that names it.
* ``vrd``, ``vg``, ``25vrd``: the training loaders' formats (``refexp.data.annotations``), one
  scene per image with its de-duplicated objects (those loaders read their files whole: the
  formats are single JSON documents). The scene's ``id`` is the image's name or id; Visual
  Genome and 2.5VRD objects keep their ``object_id`` as ``id`` (VRD has no object ids).
* ``openimages``: an Open Images style boxes CSV (``ImageID,...,LabelName,...,XMin,XMax,YMin,
  YMax``) or 2.5VRD's objects CSV (``image_id,object_id,entity,xmin,xmax,ymin,ymax``), rows
  grouped by image (the files are sorted by image id; an image id that comes back later is
  an error), with the class names from ``classes=`` (``MID,name`` rows: a class missing
  from it is an error that names the line; without ``classes=`` the labels are the MIDs).
  Streamed row by row. Boxes are normalised ``xywh``; 2.5VRD's ``object_id`` is kept.
* ``folder``: a folder of scene files (``*.json``, in name order); the id is the file's stem
  unless the file has one.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, TextIO

from .. import _refexp
from ..errors import InputError
from .scene_file import load_scene

__all__ = ["SOURCES", "iter_lines", "iter_scenes", "write_scenes"]

SOURCES = ("coco", "vrd", "vg", "25vrd", "openimages", "folder")


def iter_lines(
    path: str | Path,
    source: str,
    *,
    split: str = "all",
    classes: str | Path | None = None,
) -> Iterator[str]:
    """The scenes of a dataset as JSON lines, one per image (see the module docs).

    ``split`` applies to the training loaders' formats (VRD: ``train`` or ``test``).
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{str(p)!r} does not exist")
    if source == "coco":
        return _coco(p)
    if source in ("vrd", "vg", "25vrd"):
        return map(_dumps, _loader(p, source, split))
    if source == "openimages":
        return map(_dumps, _openimages(p, classes))
    if source == "folder":
        return map(_dumps, _folder(p))
    raise InputError(f"unknown source {source!r}; known: {', '.join(SOURCES)}")


def iter_scenes(
    path: str | Path,
    source: str,
    *,
    split: str = "all",
    classes: str | Path | None = None,
) -> Iterator[dict[str, Any]]:
    """The scenes of a dataset as documents (dicts of the scene-file schema)."""
    return map(json.loads, iter_lines(path, source, split=split, classes=classes))


def _dumps(doc: dict[str, Any]) -> str:
    return json.dumps(doc, separators=(",", ":"))


def _coco(path: Path) -> Iterator[str]:
    coco = _refexp.Coco(path)
    for start in range(0, len(coco), 4096):
        yield from coco.lines(start, 4096)


def _loader(path: Path, fmt: str, split: str) -> Iterator[dict[str, Any]]:
    from .annotations import load_images

    for im in load_images(path, fmt, split):
        if not im.labels:
            continue
        pixels = im.width > 1 or im.height > 1
        scale = [im.width, im.height, im.width, im.height] if pixels else [1.0] * 4
        doc: dict[str, Any] = {"id": im.name}
        if pixels:
            doc["image_size"] = [im.width, im.height]
        doc["box_format"] = "xywh"
        doc["objects"] = [
            {"label": lab, "box": [round(float(v) * s, 4) for v, s in zip(b, scale)]}
            for lab, b in zip(im.labels, im.boxes)
        ]
        if im.ids is not None:
            for o, i in zip(doc["objects"], im.ids):
                o["id"] = i
        yield doc


def _openimages(path: Path, classes: str | Path | None) -> Iterator[dict[str, Any]]:
    names: dict[str, str] = {}
    if classes is not None:
        with open(classes, newline="", encoding="utf-8") as f:
            names = {row[0]: row[1] for row in csv.reader(f) if len(row) >= 2}
    with path.open(newline="", encoding="utf-8") as f:
        rows = csv.DictReader(f)
        fields = {k.lower(): k for k in rows.fieldnames or []}
        need = {"image": ("imageid", "image_id"), "label": ("labelname", "entity")}
        object_id = fields.get("object_id")
        col = {}
        for key, options in need.items():
            found = next((fields[o] for o in options if o in fields), None)
            if found is None:
                raise InputError(f"{path}: no {' or '.join(options)} column")
            col[key] = found
        for k in ("xmin", "xmax", "ymin", "ymax"):
            if k not in fields:
                raise InputError(f"{path}: no {k} column")
            col[k] = fields[k]
        done: set[str] = set()
        current: str | None = None
        objects: list[dict[str, Any]] = []
        for line, row in enumerate(rows, 2):
            image = row[col["image"]]
            if image != current:
                if current is not None:
                    yield _open_scene(current, objects)
                    done.add(current)
                if image in done:
                    raise InputError(
                        f"{path}:{line}: image {image} comes back after other images; "
                        "sort the file by image id first"
                    )
                current, objects = image, []
            try:
                x0, x1 = float(row[col["xmin"]]), float(row[col["xmax"]])
                y0, y1 = float(row[col["ymin"]]), float(row[col["ymax"]])
            except ValueError as e:
                raise InputError(f"{path}:{line}: {e}") from e
            label = row[col["label"]]
            if classes is not None:
                if label not in names:
                    raise InputError(
                        f"{path}:{line}: class {label!r} is not in {str(classes)!r}; "
                        "every class needs a name there"
                    )
                label = names[label]
            obj: dict[str, Any] = {"label": label, "box": [x0, y0, x1 - x0, y1 - y0]}
            if object_id is not None:
                obj["id"] = row[object_id]
            objects.append(obj)
        if current is not None:
            yield _open_scene(current, objects)


def _open_scene(image: str, objects: list[dict[str, Any]]) -> dict[str, Any]:
    return {"id": image, "box_format": "xywh", "objects": objects}


def _folder(path: Path) -> Iterator[dict[str, Any]]:
    if not path.is_dir():
        raise InputError(f"{path} is not a folder of scene files")
    for f in sorted(path.glob("*.json")):
        s = load_scene(f)
        doc: dict[str, Any] = {"id": s.id or f.stem}
        if s.image is not None:
            doc["image"] = s.image
        if s.image_size is not None:
            doc["image_size"] = list(s.image_size)
        doc["box_format"] = s.box_format
        doc["objects"] = [{"label": lab, "box": b} for lab, b in zip(s.labels, s.boxes)]
        if s.object_ids is not None:
            for o, i in zip(doc["objects"], s.object_ids):
                o["id"] = i
        if s.depth is not None:
            for o, d in zip(doc["objects"], s.depth):
                o["depth"] = d
        yield doc


def write_scenes(
    scenes: Iterable[str | dict[str, Any]], out: str | Path, *, shard_size: int = 100_000
) -> dict[str, Any]:
    """Writes scenes (JSON lines or documents) as JSON Lines: to ``out`` when it ends in
    ``.jsonl`` (or is ``-``, stdout), else into the folder ``out`` as ``part-00000.jsonl``,
    ... of ``shard_size`` scenes each. Returns a summary (scenes, files)."""
    if shard_size < 1:
        raise InputError(f"shard_size must be >= 1, got {shard_size}")
    target = str(out)
    files: list[str] = []
    count = 0
    if target == "-":
        import sys

        for doc in scenes:
            _line(sys.stdout, doc)
            count += 1
        return {"scenes": count, "files": ["-"]}
    if target.endswith(".jsonl"):
        Path(target).parent.mkdir(parents=True, exist_ok=True)
        with open(target, "w", encoding="utf-8") as f:
            for doc in scenes:
                _line(f, doc)
                count += 1
        return {"scenes": count, "files": [target]}
    folder = Path(target)
    folder.mkdir(parents=True, exist_ok=True)
    handle: TextIO | None = None
    try:
        for doc in scenes:
            if count % shard_size == 0:
                if handle is not None:
                    handle.close()
                name = folder / f"part-{count // shard_size:05d}.jsonl"
                files.append(str(name))
                handle = open(name, "w", encoding="utf-8")
            assert handle is not None
            _line(handle, doc)
            count += 1
    finally:
        if handle is not None:
            handle.close()
    return {"scenes": count, "files": files}


def _line(f: TextIO, doc: str | dict[str, Any]) -> None:
    f.write(doc if isinstance(doc, str) else _dumps(doc))
    f.write("\n")
