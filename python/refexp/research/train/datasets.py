"""Training sets for RPN and RIN, as the paper's section "Training Data" builds them.

* RPN: (target box, reference box) → relation, from the annotated triples, balanced to the same
  count per relation.
* RIN: informative = an annotated (subject, relation, object); uninformative = a pair of the
  same image for which the paper's geometric rule for that relation holds but no such relation
  is annotated. Balanced: the same count of informative and uninformative per relation.
* Mirroring (x → 1 − x − w, left ↔ right) is a label-preserving augmentation.
* Splits are by image: an image's pairs never straddle two splits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._refexp import MIRRORED
from ...data.annotations import RELATIONS, AnnotatedImage
from ...errors import InputError
from ...model import rule_relations

#: The relation each relation index becomes in a mirrored image (the engine's table).
MIRROR = [RELATIONS.index(k) for k in MIRRORED]
#: The converse of each relation: "A left of B" is "B right of A".
CONVERSE = [
    RELATIONS.index(k)
    for k in ("left_of", "right_of", "at_bottom_of", "on_top_of", "behind", "in_front_of")
]


def rules_of(boxes: np.ndarray) -> np.ndarray:
    """The paper's geometric rules (the engine's, ``refexp.rule_relations``) for every ordered
    pair of an image's ``(x, y, w, h)`` boxes: ``out[i, j, r]``."""
    k = len(boxes)
    t, ref = np.repeat(boxes, k, 0), np.tile(boxes, (k, 1))
    return np.asarray(rule_relations(t, ref, box_format="xywh")).reshape(k, k, 6)


def mirror_images(images: list[AnnotatedImage]) -> list[AnnotatedImage]:
    """Each image mirrored horizontally: x → 1 − x − w and left ↔ right."""
    out = []
    for im in images:
        b = im.boxes.copy()
        b[:, 0] = 1 - im.boxes[:, 0] - im.boxes[:, 2]
        rels = {(s, o, MIRROR[r]) for (s, o, r) in im.relations}
        negs = {(s, o, MIRROR[r]) for (s, o, r) in im.negatives}
        covers = None if im.covers is None else frozenset(MIRROR[r] for r in im.covers)
        out.append(
            AnnotatedImage(
                im.name + "#mirror",
                im.width,
                im.height,
                b,
                im.labels,
                rels,
                negs,
                covers,
            )
        )
    return out


@dataclass
class PairSet:
    """Inputs ``x`` (M, 8) for RPN or (M, 14) for RIN, targets ``y``, the relation of each row
    and the image each row came from."""

    x: np.ndarray
    y: np.ndarray
    relation: np.ndarray
    image: np.ndarray

    def __len__(self) -> int:
        return len(self.y)

    def subset(self, mask: np.ndarray) -> PairSet:
        return PairSet(self.x[mask], self.y[mask], self.relation[mask], self.image[mask])

    def counts(self) -> dict[str, int]:
        return {k: int((self.relation == i).sum()) for i, k in enumerate(RELATIONS)}


def _balance(groups: dict[int, Any], per: int | None, rng: np.random.Generator) -> dict[int, Any]:
    n = min(len(v) for v in groups.values()) if per is None else per
    out = {}
    for k, rows in groups.items():
        if len(rows) < n or n == 0:
            raise InputError(
                f"cannot balance: {len(rows)} examples for relation {RELATIONS[k]}, {n} needed"
            )
        idx = rng.permutation(len(rows))[:n]
        out[k] = [rows[i] for i in sorted(idx)]
    return out


def _sources(images: list[AnnotatedImage], mirror: bool) -> list[tuple[AnnotatedImage, int]]:
    """The images (and their mirrored copies), each with the index of the image it came from:
    a mirrored copy shares its original's index, so splits by image keep them together."""
    pairs = list(zip(images, range(len(images))))
    if mirror:
        pairs += list(zip(mirror_images(images), range(len(images))))
    return pairs


def rpn_set(
    images: list[AnnotatedImage],
    per_relation: int | None = None,
    seed: int = 0,
    mirror: bool = True,
    balance: bool = True,
) -> PairSet:
    """The RPN set: one row per annotated triple (plus mirrored copies), balanced."""
    rng = np.random.default_rng(seed)
    groups: dict[int, list[Any]] = {r: [] for r in range(6)}
    for im, img in _sources(images, mirror):
        for s, o, r in sorted(im.relations):
            groups[r].append((np.concatenate([im.boxes[s], im.boxes[o]]), r, img))
    if balance:
        groups = _balance(groups, per_relation, rng)
    rows = [row for r in range(6) for row in groups[r]]
    return PairSet(
        np.asarray([x for x, _, _ in rows], dtype=np.float32).reshape(-1, 8),
        np.asarray([r for _, r, _ in rows], dtype=np.int64),
        np.asarray([r for _, r, _ in rows], dtype=np.int64),
        np.asarray([i for _, _, i in rows], dtype=np.int64),
    )


def rin_set(
    images: list[AnnotatedImage],
    per_relation: int | None = None,
    seed: int = 0,
    mirror: bool = True,
    balance: bool = True,
) -> PairSet:
    """The RIN set: informative (annotated) and uninformative (rule holds, not annotated)
    rows, ``per_relation`` of each per relation (default: the largest balanced count)."""
    rng = np.random.default_rng(seed)
    pos: dict[int, list[Any]] = {r: [] for r in range(6)}
    neg: dict[int, list[Any]] = {r: [] for r in range(6)}
    eye = np.eye(6, dtype=np.float32)
    for im, img in _sources(images, mirror):
        for s, o, r in sorted(im.relations):
            pos[r].append((np.concatenate([im.boxes[s], im.boxes[o], eye[r]]), 1, img))
        for s, o, r in sorted(im.negatives):
            neg[r].append((np.concatenate([im.boxes[s], im.boxes[o], eye[r]]), 0, img))
        k = len(im.boxes)
        asked = range(6) if im.covers is None else sorted(im.covers)
        holds = rules_of(im.boxes)
        for i in range(k):
            for j in range(k):
                if i == j:
                    continue
                for r in asked:
                    if (i, j, r) in im.relations or (i, j, r) in im.negatives:
                        continue
                    if holds[i, j, r]:
                        neg[r].append((np.concatenate([im.boxes[i], im.boxes[j], eye[r]]), 0, img))
    rows: list[Any] = []
    if balance:
        n = min(min(len(pos[r]), len(neg[r])) for r in range(6))
        if per_relation is not None:
            n = min(n, per_relation)
        pos = _balance(pos, n, rng)
        neg = _balance(neg, n, rng)
    for r in range(6):
        rows += [(x, y, r, i) for x, y, i in pos[r]] + [(x, y, r, i) for x, y, i in neg[r]]
    return PairSet(
        np.asarray([x for x, _, _, _ in rows], dtype=np.float32).reshape(-1, 14),
        np.asarray([y for _, y, _, _ in rows], dtype=np.float32),
        np.asarray([r for _, _, r, _ in rows], dtype=np.int64),
        np.asarray([i for _, _, _, i in rows], dtype=np.int64),
    )


#: Relations whose absence the box centres alone prove: "left of" cannot hold when the
#: target's centre is not left of the reference's, and so on. Front and behind are depth.
GEOMETRIC_NEGATIVES = {
    RELATIONS.index("right_of"): (0, -1),  # (axis, sign): false when sign * (c_t - c_r) >= 0
    RELATIONS.index("left_of"): (0, 1),
    RELATIONS.index("on_top_of"): (1, 1),
    RELATIONS.index("at_bottom_of"): (1, -1),
}


#: The four relations in the image plane; front and behind are depth.
IN_PLANE = frozenset(
    RELATIONS.index(k) for k in ("right_of", "left_of", "on_top_of", "at_bottom_of")
)


def rpn_multilabel_set(
    images: list[AnnotatedImage],
    mirror: bool = True,
    geometric: bool = True,
    exclusive_plane: bool = False,
) -> PairSet:
    """The set of a multi-label (sigmoid) RPN: one row per ordered pair that any annotation
    touches, ``y`` (M, 6) with 1 (present), 0 (absent) or NaN (unknown, left out of the loss).

    * an annotated (s, o, r): r present for (s, o); its converse present for (o, s); and the
      converse absent for (s, o), r absent for (o, s) ("left of" excludes "right of");
    * people's negatives (2.5VRD "about the same distance"): absent;
    * with ``geometric``, the centre rules of ``GEOMETRIC_NEGATIVES`` mark more absences;
    * with ``exclusive_plane``, an annotated in-plane relation (left, right, on top, at the
      bottom) marks the other three absent: the annotator named the pair's relation in the
      image plane; depth (front, behind) stays independent;
    * a label that the annotations give both ways stays unknown.

    ``relation`` holds each row's first present relation (or -1), for counts and folds.
    """
    rows_x: list[np.ndarray] = []
    rows_y: list[np.ndarray] = []
    rows_img: list[int] = []
    for im, img in _sources(images, mirror):
        pos: dict[tuple[int, int], set[int]] = {}
        neg: dict[tuple[int, int], set[int]] = {}
        for s, o, r in sorted(im.relations):
            pos.setdefault((s, o), set()).add(r)
            pos.setdefault((o, s), set()).add(CONVERSE[r])
            neg.setdefault((s, o), set()).add(CONVERSE[r])
            neg.setdefault((o, s), set()).add(r)
            if exclusive_plane and r in IN_PLANE:
                neg[(s, o)] |= IN_PLANE - {r}
                neg[(o, s)] |= IN_PLANE - {CONVERSE[r]}
        for s, o, r in sorted(im.negatives):
            neg.setdefault((s, o), set()).add(r)
        centre = im.boxes[:, :2] + im.boxes[:, 2:] / 2
        for s, o in sorted(set(pos) | set(neg)):
            y = np.full(6, np.nan, dtype=np.float32)
            p, n = pos.get((s, o), set()), neg.get((s, o), set())
            if geometric:
                for r, (axis, sign) in GEOMETRIC_NEGATIVES.items():
                    if sign * (centre[s, axis] - centre[o, axis]) >= 0:
                        n = n | {r}
            for r in p - n:
                y[r] = 1.0
            for r in n - p:
                y[r] = 0.0
            rows_x.append(np.concatenate([im.boxes[s], im.boxes[o]]))
            rows_y.append(y)
            rows_img.append(img)
    labels = np.asarray(rows_y, dtype=np.float32).reshape(-1, 6)
    first = np.where((labels == 1).any(axis=1), np.argmax(labels == 1, axis=1), -1)
    return PairSet(
        np.asarray(rows_x, dtype=np.float32).reshape(-1, 8),
        labels,
        first.astype(np.int64),
        np.asarray(rows_img, dtype=np.int64),
    )


def split_by_image(image_ids: np.ndarray, folds: int, seed: int = 0) -> np.ndarray:
    """A fold number per row such that all rows of one image share a fold."""
    uniq = np.unique(image_ids)
    perm = np.random.default_rng(seed).permutation(len(uniq))
    fold_of = dict(zip(uniq[perm].tolist(), (np.arange(len(uniq)) % folds).tolist()))
    return np.asarray([fold_of[i] for i in image_ids.tolist()], dtype=np.int64)
