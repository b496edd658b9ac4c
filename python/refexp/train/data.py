"""Loading relation annotations (VRD and Visual Genome) into one form: per image, its
de-duplicated objects (normalised ``(x, y, w, h)`` boxes, the core's encoding) and the annotated
(subject, relation, object) triples whose predicate the mapping table sends onto one of the six
relations."""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .. import _refexp
from ..errors import InputError

RELATIONS: tuple[str, ...] = _refexp.RELATIONS


@dataclass(frozen=True)
class Mapping:
    """A declared predicate → relation table (kept as JSON in ``refexp/train/mappings``)."""

    name: str
    dataset: str
    table: dict[str, int]  # normalised predicate -> relation index

    def relation_of(self, predicate: str) -> int | None:
        return self.table.get(_norm(predicate))


def _norm(s: str) -> str:
    return " ".join(str(s).lower().split())


def load_mapping(name_or_path: str) -> Mapping:
    """A bundled mapping by name (``vrd``, ``vrd-with-on``, ``vg``) or a JSON file."""
    p = Path(name_or_path)
    if p.suffix == ".json" and p.is_file():
        doc = json.loads(p.read_text())
    else:
        ref = resources.files("refexp.train") / "mappings" / f"{name_or_path}.json"
        if not ref.is_file():
            raise InputError(f"unknown mapping {name_or_path!r} (bundled: vrd, vrd-with-on, vg)")
        doc = json.loads(ref.read_text())
    table: dict[str, int] = {}
    for key, preds in doc["relations"].items():
        if key not in RELATIONS:
            raise InputError(f"mapping {doc.get('name')}: unknown relation {key!r}")
        for pr in preds:
            if _norm(pr) in table:
                raise InputError(f"mapping {doc.get('name')}: predicate {pr!r} mapped twice")
            table[_norm(pr)] = RELATIONS.index(key)
    return Mapping(doc.get("name", p.stem), doc.get("dataset", ""), table)


@dataclass
class AnnotatedImage:
    """One image: objects and their annotated relations (indices into ``boxes``)."""

    name: str
    width: float
    height: float
    boxes: np.ndarray  # (K, 4) float32, normalised (x, y, w, h)
    labels: list[str]
    relations: set[tuple[int, int, int]] = field(default_factory=set)  # (subject, object, rel)
    annotated_pairs: set[tuple[int, int]] = field(default_factory=set)  # any predicate


class _Objects:
    """De-duplicates objects of one image by (label, pixel box)."""

    def __init__(self, width: float, height: float) -> None:
        self.w, self.h = width, height
        self.index: dict[tuple[str, tuple[float, ...]], int] = {}
        self.boxes: list[list[float]] = []
        self.labels: list[str] = []

    def add(self, label: str, x: float, y: float, w: float, h: float) -> int:
        key = (label, (x, y, w, h))
        if key not in self.index:
            self.index[key] = len(self.boxes)
            self.boxes.append([x / self.w, y / self.h, w / self.w, h / self.h])
            self.labels.append(label)
        return self.index[key]

    def image(
        self, name: str, rels: set[tuple[int, int, int]], pairs: set[tuple[int, int]]
    ) -> AnnotatedImage:
        boxes = np.asarray(self.boxes, dtype=np.float32).reshape(-1, 4)
        return AnnotatedImage(name, self.w, self.h, boxes, self.labels, rels, pairs)


def _valid(x: float, y: float, w: float, h: float, W: float, H: float) -> bool:
    return w > 0 and h > 0 and x >= 0 and y >= 0 and x + w <= W * 1.02 and y + h <= H * 1.02


def load_vrd(
    root: Any, split: str = "train", mapping: Mapping | None = None
) -> list[AnnotatedImage]:
    """VRD as distributed with ReferringRelationships: ``annotations_{split}.json`` with boxes
    ``[ymin, ymax, xmin, xmax]`` in pixels, ``{split}_image_metadata.json``, ``objects.json``,
    ``predicates.json``. Images without metadata are skipped."""
    root = Path(root)
    mapping = mapping or load_mapping("vrd")
    ann = json.loads((root / f"annotations_{split}.json").read_text())
    meta = json.loads((root / f"{split}_image_metadata.json").read_text())
    objects = json.loads((root / "objects.json").read_text())
    predicates = json.loads((root / "predicates.json").read_text())
    images = []
    for name in sorted(ann):
        if name not in meta:
            continue
        W, H = float(meta[name]["width"]), float(meta[name]["height"])
        objs = _Objects(W, H)
        rels: set[tuple[int, int, int]] = set()
        pairs: set[tuple[int, int]] = set()
        for a in ann[name]:
            ids = []
            for role in ("subject", "object"):
                ymin, ymax, xmin, xmax = (float(v) for v in a[role]["bbox"])
                box = (xmin, ymin, xmax - xmin, ymax - ymin)
                if not _valid(*box, W, H):
                    break
                ids.append(objs.add(objects[a[role]["category"]], *box))
            if len(ids) != 2 or ids[0] == ids[1]:
                continue
            pairs.add((ids[0], ids[1]))
            r = mapping.relation_of(predicates[a["predicate"]])
            if r is not None:
                rels.add((ids[0], ids[1], r))
        if objs.boxes:
            images.append(objs.image(name, rels, pairs))
    return images


#: Splits every loader accepts. "all" is every image of a dataset without official splits.
SPLITS = ("train", "test", "all")
#: Datasets without an official split hold out one image in this many for testing.
HELD_OUT_EVERY = 10


def split_of(image_id: Any) -> str:
    """The split of an image of a dataset without an official one (Visual Genome): "test"
    for one image in ``HELD_OUT_EVERY``, chosen by a stable hash (CRC-32) of its id, else
    "train". Training, ``refexp evaluate-model`` and ``refexp eval`` all split through here,
    so a model trained on "train" is never scored on its own images."""
    return "test" if zlib.crc32(str(image_id).encode()) % HELD_OUT_EVERY == 0 else "train"


def _check_split(split: str) -> None:
    if split not in SPLITS:
        raise InputError(f"unknown split {split!r} (one of {', '.join(SPLITS)})")


def load_vg(root: Any, mapping: Mapping | None = None, split: str = "all") -> list[AnnotatedImage]:
    """Visual Genome: ``relationships.json`` (per image ``relationships`` with ``predicate``,
    ``subject`` / ``object`` holding ``x, y, w, h`` pixels and ``name`` or ``names``) and
    ``image_data.json`` (``image_id`` or ``id``, ``width``, ``height``). ``split`` keeps the
    images :func:`split_of` assigns to it ("all": every image)."""
    _check_split(split)
    root = Path(root)
    mapping = mapping or load_mapping("vg")
    rel_doc = json.loads((root / "relationships.json").read_text())
    meta = {}
    for d in json.loads((root / "image_data.json").read_text()):
        meta[d.get("image_id", d.get("id"))] = (float(d["width"]), float(d["height"]))
    images = []
    for entry in rel_doc:
        iid = entry.get("image_id", entry.get("id"))
        if iid not in meta or (split != "all" and split_of(iid) != split):
            continue
        W, H = meta[iid]
        objs = _Objects(W, H)
        rels: set[tuple[int, int, int]] = set()
        pairs: set[tuple[int, int]] = set()
        for rel in entry.get("relationships", []):
            ids = []
            for role in ("subject", "object"):
                o = rel[role]
                label = o.get("name") or (o.get("names") or [""])[0]
                box = (float(o["x"]), float(o["y"]), float(o["w"]), float(o["h"]))
                if not label or not _valid(*box, W, H):
                    break
                ids.append(objs.add(_norm(label), *box))
            if len(ids) != 2 or ids[0] == ids[1]:
                continue
            pairs.add((ids[0], ids[1]))
            r = mapping.relation_of(rel.get("predicate", ""))
            if r is not None:
                rels.add((ids[0], ids[1], r))
        if objs.boxes:
            images.append(objs.image(str(iid), rels, pairs))
    return images


def load_images(
    root: Any, fmt: str, split: str = "train", mapping: str | None = None
) -> list[AnnotatedImage]:
    """Either loader by format name (``vrd`` or ``vg``) and split: VRD's own files
    (``train``, ``test``), or :func:`split_of` for VG."""
    m = load_mapping(mapping or fmt)
    if fmt == "vrd":
        if split not in ("train", "test"):
            raise InputError(f"VRD has the splits train and test, not {split!r}")
        return load_vrd(root, split, m)
    if fmt == "vg":
        return load_vg(root, m, split)
    raise InputError(f"unknown data format {fmt!r} (vrd or vg)")
