"""Loading relation annotations (VRD and Visual Genome) into one form: per image, its
de-duplicated objects (normalised ``(x, y, w, h)`` boxes, the core's encoding) and the annotated
(subject, relation, object) triples whose predicate the mapping table sends onto one of the six
relations."""

from __future__ import annotations

import csv
import json
import zlib
from collections.abc import Callable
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
    """A declared predicate → relation table (kept as JSON in ``refexp/data/mappings``)."""

    name: str
    dataset: str
    table: dict[str, int]  # normalised predicate -> relation index
    #: Predicates read as left/right by the box centres when side by side (see `side_of`).
    side_by_side: frozenset[str] = frozenset()
    #: Side by side: the horizontal centre offset is at least this times the vertical one.
    side_by_side_ratio: float = 2.0

    def relation_of(self, predicate: str) -> int | None:
        return self.table.get(_norm(predicate))

    def side_of(self, predicate: str, subject: Any, obj: Any) -> int | None:
        """For a side-by-side predicate ("next to"), "to the left of" or "to the right of"
        by the centres of two ``(x, y, w, h)`` boxes when the horizontal offset is at least
        ``side_by_side_ratio`` times the vertical one; else None."""
        if _norm(predicate) not in self.side_by_side:
            return None
        dx = (subject[0] + subject[2] / 2) - (obj[0] + obj[2] / 2)
        dy = (subject[1] + subject[3] / 2) - (obj[1] + obj[3] / 2)
        if abs(dx) < self.side_by_side_ratio * abs(dy) or dx == 0:
            return None
        return RELATIONS.index("left_of" if dx < 0 else "right_of")


def _norm(s: str) -> str:
    return " ".join(str(s).lower().split())


def load_mapping(name_or_path: str) -> Mapping:
    """A bundled mapping by name (``vrd``, ``vrd-sides``, ``vrd-with-on``, ``vg``, ``25vrd``)
    or a JSON file."""
    p = Path(name_or_path)
    if p.suffix == ".json" and p.is_file():
        doc = json.loads(p.read_text())
    else:
        ref = resources.files("refexp.data") / "mappings" / f"{name_or_path}.json"
        if not ref.is_file():
            raise InputError(
                f"unknown mapping {name_or_path!r} "
                "(bundled: vrd, vrd-sides, vrd-with-on, vg, 25vrd)"
            )
        doc = json.loads(ref.read_text())
    table: dict[str, int] = {}
    for key, preds in doc["relations"].items():
        if key not in RELATIONS:
            raise InputError(f"mapping {doc.get('name')}: unknown relation {key!r}")
        for pr in preds:
            if _norm(pr) in table:
                raise InputError(f"mapping {doc.get('name')}: predicate {pr!r} mapped twice")
            table[_norm(pr)] = RELATIONS.index(key)
    sides = frozenset(_norm(v) for v in doc.get("side_by_side", []))
    clash = sorted(sides & set(table))
    if clash:
        raise InputError(f"mapping {doc.get('name')}: {clash} both mapped and side by side")
    ratio = float(doc.get("side_by_side_ratio", 2.0))
    return Mapping(doc.get("name", p.stem), doc.get("dataset", ""), table, sides, ratio)


@dataclass
class AnnotatedImage:
    """One image: objects and their annotated relations (indices into ``boxes``)."""

    name: str
    width: float
    height: float
    boxes: np.ndarray  # (K, 4) float32, normalised (x, y, w, h)
    labels: list[str]
    relations: set[tuple[int, int, int]] = field(default_factory=set)  # (subject, object, rel)
    #: (subject, object, rel) that people judged false (2.5VRD's "about the same distance").
    negatives: set[tuple[int, int, int]] = field(default_factory=set)
    #: The relations this image's annotators were asked about (None: all six). A relation
    #: outside it is unknown here, so it yields no "not annotated" negatives.
    covers: frozenset[int] | None = None
    #: The source's id of each object (Visual Genome's object_id, 2.5VRD's object_id), when
    #: the source has ids (VRD has none).
    ids: list[str] | None = None


class _Objects:
    """De-duplicates objects of one image by (label, pixel box)."""

    def __init__(self, width: float, height: float) -> None:
        self.w, self.h = width, height
        self.index: dict[tuple[str, tuple[float, ...]], int] = {}
        self.boxes: list[list[float]] = []
        self.labels: list[str] = []
        self.ids: list[str | None] = []

    def add(self, label: str, x: float, y: float, w: float, h: float, source_id: Any = None) -> int:
        """The object's index; an object seen again keeps its first source id."""
        key = (label, (x, y, w, h))
        if key not in self.index:
            self.index[key] = len(self.boxes)
            self.boxes.append([x / self.w, y / self.h, w / self.w, h / self.h])
            self.labels.append(label)
            self.ids.append(None if source_id is None else str(source_id))
        return self.index[key]

    def image(self, name: str, rels: set[tuple[int, int, int]]) -> AnnotatedImage:
        boxes = np.asarray(self.boxes, dtype=np.float32).reshape(-1, 4)
        ids = [i for i in self.ids if i is not None]
        known = ids if len(ids) == len(self.ids) else None
        return AnnotatedImage(name, self.w, self.h, boxes, self.labels, rels, ids=known)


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
            pred = predicates[a["predicate"]]
            r = mapping.relation_of(pred)
            if r is None and mapping.side_by_side:
                r = mapping.side_of(pred, objs.boxes[ids[0]], objs.boxes[ids[1]])
            if r is not None:
                rels.add((ids[0], ids[1], r))
        if objs.boxes:
            images.append(objs.image(name, rels))
    return images


#: Splits every loader accepts. "all" is every image of a dataset without official splits.
SPLITS = ("train", "test", "all")
#: Datasets without an official split hold out one image in this many for testing.
HELD_OUT_EVERY = 10


def split_of(image_id: Any, every: int = HELD_OUT_EVERY) -> str:
    """The split of an image of a dataset without an official test split: "test" for one
    image in ``every``, chosen by a stable hash (CRC-32) of its id, else "train". Visual
    Genome uses one in ten; 2.5VRD holds out half of its validation images. Training,
    ``refexp evaluate-model`` and ``refexp eval`` all split through here, so a model trained
    on "train" is never scored on its own images."""
    return "test" if zlib.crc32(str(image_id).encode()) % every == 0 else "train"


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
        for rel in entry.get("relationships", []):
            ids = []
            for role in ("subject", "object"):
                o = rel[role]
                label = o.get("name") or (o.get("names") or [""])[0]
                box = (float(o["x"]), float(o["y"]), float(o["w"]), float(o["h"]))
                if not label or not _valid(*box, W, H):
                    break
                ids.append(objs.add(_norm(label), *box, source_id=o.get("object_id")))
            if len(ids) != 2 or ids[0] == ids[1]:
                continue
            r = mapping.relation_of(rel.get("predicate", ""))
            if r is not None:
                rels.add((ids[0], ids[1], r))
        if objs.boxes:
            images.append(objs.image(str(iid), rels))
    return images


#: 2.5VRD's validation images held out for testing: one in this many (half).
DEPTH_HELD_OUT_EVERY = 2


def load_25vrd(
    root: Any, split: str = "train", mapping: Mapping | None = None
) -> list[AnnotatedImage]:
    """2.5VRD human depth order (``{train,validation}_{objects,pairs}.csv``,
    ``class_names.csv``), each image's annotated objects as one scene.

    * distance 1 (object 1 is closer): (1 in front of 2) and (2 behind 1); distance 2 the
      other way round (the ``25vrd`` mapping names the two readings);
    * distance 3 (about the same): both relations false for both orders (``negatives``);
    * 0 (not sure) and -1 (no majority) are dropped.

    Splits: ``train`` is the train files plus the validation images that :func:`split_of`
    (``every=DEPTH_HELD_OUT_EVERY``) keeps for training; ``test`` is the other validation
    images (every pair of their annotated objects is labelled); ``all`` is everything.
    """
    _check_split(split)
    root = Path(root)
    mapping = mapping or load_mapping("25vrd")
    closer, farther = mapping.relation_of("closer"), mapping.relation_of("farther")
    if closer is None or farther is None:
        raise InputError(f"mapping {mapping.name}: 2.5VRD needs 'closer' and 'farther'")
    names = {}
    with open(root / "class_names.csv", newline="", encoding="utf-8") as f:
        for row in csv.reader(f):
            if len(row) >= 2:
                names[row[0]] = _norm(row[1])
    parts: list[tuple[str, Callable[[str], bool]]] = []
    if split in ("train", "all"):
        parts.append(("train", lambda _iid: True))
    if split in ("train", "test", "all"):
        keep = "all" if split == "all" else split
        parts.append(
            (
                "validation",
                lambda iid: keep == "all" or split_of(iid, DEPTH_HELD_OUT_EVERY) == keep,
            )
        )
    images = []
    for part, wanted in parts:
        objects: dict[str, dict[str, tuple[str, float, float, float, float]]] = {}
        with open(root / f"{part}_objects.csv", newline="", encoding="utf-8") as f:
            for r in csv.DictReader(f):
                if not wanted(r["image_id"]):
                    continue
                x0, x1 = float(r["xmin"]), float(r["xmax"])
                y0, y1 = float(r["ymin"]), float(r["ymax"])
                label = names.get(r["entity"], r["entity"])
                objects.setdefault(r["image_id"], {})[r["object_id"]] = (
                    label, x0, y0, x1 - x0, y1 - y0,
                )  # fmt: skip
        pairs: dict[str, list[tuple[str, str, int]]] = {}
        with open(root / f"{part}_pairs.csv", newline="", encoding="utf-8") as f:
            for r in csv.DictReader(f):
                d = int(r["distance"])
                if r["image_id_1"] in objects and r["image_id_1"] == r["image_id_2"] and d > 0:
                    pairs.setdefault(r["image_id_1"], []).append(
                        (r["object_id_1"], r["object_id_2"], d)
                    )
        for iid in sorted(pairs):
            objs = _Objects(1.0, 1.0)
            index = {}
            for oid, (label, x, y, w, h) in sorted(objects[iid].items()):
                if _valid(x, y, w, h, 1.0, 1.0):
                    index[oid] = objs.add(label, x, y, w, h, source_id=oid)
            rels: set[tuple[int, int, int]] = set()
            negs: set[tuple[int, int, int]] = set()
            for a, b, d in pairs[iid]:
                if a not in index or b not in index or index[a] == index[b]:
                    continue
                i, j = index[a], index[b]
                if d == 2:
                    i, j = j, i
                if d in (1, 2):  # i is closer than j
                    rels |= {(i, j, closer), (j, i, farther)}
                elif d == 3:
                    negs |= {(i, j, closer), (i, j, farther), (j, i, closer), (j, i, farther)}
            if rels or negs:
                im = objs.image(f"{part}/{iid}", rels)
                im.negatives = negs
                im.covers = frozenset({closer, farther})
                images.append(im)
    return images


#: Dataset formats and the file that tells each apart in a folder.
FORMATS = {"vrd": "annotations_train.json", "vg": "relationships.json", "25vrd": "train_pairs.csv"}


def detect_format(root: Any) -> str:
    """The format of a dataset folder, from the files in it."""
    for fmt, marker in FORMATS.items():
        if (Path(root) / marker).is_file():
            return fmt
    raise InputError(
        f"{root}: not a VRD, Visual Genome or 2.5VRD folder (none of "
        f"{', '.join(FORMATS.values())} found)"
    )


def load_images(
    root: Any, fmt: str | None, split: str = "train", mapping: str | None = None
) -> list[AnnotatedImage]:
    """Any loader by format name (``vrd``, ``vg``, ``25vrd``; None: detected from the folder)
    and split: VRD's own files (``train``, ``test``), or :func:`split_of` for the others."""
    fmt = fmt or detect_format(root)
    m = load_mapping(mapping or fmt)
    if fmt == "vrd":
        if split not in ("train", "test"):
            raise InputError(f"VRD has the splits train and test, not {split!r}")
        return load_vrd(root, split, m)
    if fmt == "vg":
        return load_vg(root, m, split)
    if fmt == "25vrd":
        return load_25vrd(root, split, m)
    raise InputError(f"unknown data format {fmt!r} ({', '.join(FORMATS)})")
