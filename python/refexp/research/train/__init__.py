"""Training RPN and RIN on real relation annotations (VRD, Visual Genome). Needs the ``train``
extra (torch, tqdm) for fitting; loading and dataset building need numpy only."""

from __future__ import annotations

from ...data.annotations import (
    AnnotatedImage,
    Mapping,
    load_images,
    load_mapping,
    load_vg,
    load_vrd,
)
from .datasets import (
    PairSet,
    mirror_images,
    rin_set,
    rpn_set,
    split_by_image,
)

__all__ = [
    "AnnotatedImage",
    "Mapping",
    "PairSet",
    "load_images",
    "load_mapping",
    "load_vg",
    "load_vrd",
    "mirror_images",
    "rin_set",
    "rpn_set",
    "split_by_image",
]
