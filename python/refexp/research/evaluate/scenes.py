"""The benchmark's scenes (annotated images, near-duplicates merged), what a method says
(`Said`), and the benchmark's vocabulary (methods, outcomes, forms, the sigma/lead grid)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._convert import ious, to_xyxy
from ..._refexp import MIRRORED, RELATIONS

__all__ = [
    "FORMS",
    "MARGINS",
    "METHODS",
    "MIRROR",
    "OUTCOMES",
    "SIGMAS",
    "BenchScene",
    "Said",
    "benchmark_scenes",
]

METHODS = ("checked", "learned", "krreg", "nearest", "random")
OUTCOMES = ("correct", "unclear", "wrong", "none")
FORMS = ("type", "relation", "relations", "position", "next_to", "between", "to_you")
#: What each relation becomes in a mirrored scene, where it changes (the engine's table).
MIRROR = {k: m for k, m in zip(RELATIONS, MIRRORED) if k != m}
SIGMAS = (0.1, 0.3, 1.0)
MARGINS = (0.05, 0.1, 0.2)


@dataclass(frozen=True)
class BenchScene:
    """One image's objects: normalised (x, y, w, h) boxes, labels and the annotated
    (subject, object, relation index) triples."""

    name: str
    boxes: np.ndarray
    labels: list[str]
    relations: frozenset[tuple[int, int, int]] = frozenset()

    def targets(self) -> list[int]:
        """Objects with at least one other object of their class."""
        count = Counter(self.labels)
        return [i for i, v in enumerate(self.labels) if count[v] > 1]

    def mirrored(self) -> BenchScene:
        """The scene flipped left to right (x -> 1 - x - w), nothing clipped: a box that
        reached past the right edge reaches past the left one (within the engine's
        `COORD_TOLERANCE`)."""
        b = self.boxes.copy()
        b[:, 0] = 1.0 - b[:, 0] - b[:, 2]
        return BenchScene(self.name + "~mirror", b, self.labels, self.relations)


@dataclass(frozen=True)
class Said:
    """What a method said for a target (a subset of `refexp.Expression`'s fields)."""

    target: int
    target_label: str
    relations: tuple[str, ...]
    reference: int | None
    reference_label: str | None
    text: str
    found: bool = True
    form: str = "relation"
    references: tuple[int, ...] = ()
    position: tuple[str, int] | None = None
    unique: bool = False

    def parts(
        self, mirrored: bool = False
    ) -> tuple[str, frozenset[tuple[str, int]], tuple[str, int] | None]:
        """The form, the (relation, reference) pairs and the position said; with
        ``mirrored``, what they become in the mirrored scene (left and right swapped)."""
        flip = MIRROR if mirrored else {}
        refs = self.references or ((self.reference,) if self.reference is not None else ())
        if len(refs) != len(self.relations):  # KRREG: several relations, one reference
            refs = refs[:1] * len(self.relations)
        pairs = frozenset((flip.get(r, r), int(v)) for r, v in zip(self.relations, refs))
        pos = self.position
        if pos is not None and mirrored:
            pos = ({"left": "right", "right": "left"}.get(pos[0], pos[0]), pos[1])
        return self.form, pairs, pos


def benchmark_scenes(images: Sequence[Any], merge_iou: float = 0.9) -> list[BenchScene]:
    """Scenes from `refexp.train.load_images(...)` output, near-duplicate boxes merged."""
    scenes = []
    for im in images:
        keep: list[int] = []
        alias: dict[int, int] = {}
        corners = to_xyxy(im.boxes, "xywh")
        for i in range(len(im.labels)):
            same = next(
                (
                    k
                    for k in keep
                    if im.labels[k] == im.labels[i]
                    and ious(corners[[k]], corners[i])[0] >= merge_iou
                ),
                None,
            )
            if same is None:
                alias[i] = len(keep)
                keep.append(i)
            else:
                alias[i] = alias[same]
        rels = frozenset(
            (alias[s], alias[o], r) for s, o, r in im.relations if alias[s] != alias[o]
        )
        boxes = np.asarray(im.boxes, dtype=np.float32)[keep].reshape(-1, 4)
        scenes.append(BenchScene(im.name, boxes, [im.labels[k] for k in keep], rels))
    return scenes
