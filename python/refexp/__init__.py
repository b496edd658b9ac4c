"""refexp: unambiguous spatial referring expressions for robots.

``refexp.describe(boxes, labels, t)`` says which object ``t`` is, in words a person understands
at once: "the cup to the left of the laptop". It implements Doğan, Kalkan & Leite, *Learning to
Generate Unambiguous Spatial Referring Expressions for Real-World Environments* (IROS 2019),
with KRREG (Kunze et al. 2017) as the baseline. The work runs in Rust; the GIL is released.

Box conventions: image axes, x to the right and y downwards. "to the left of" is image-left
(``frame="facing"`` speaks for a listener facing the camera). The paper's rules read "in front
of" as lower in the image and "behind" as higher; the bundled model learned them from people's
depth judgements (2.5VRD), and ``depth=`` (metres per object, from an RGB-D camera) decides
them outright. For a stream of frames, `Speaker` keeps the words stable.
"""

from __future__ import annotations

from typing import Any

from ._refexp import (
    COORD_TOLERANCE,
    DEFAULT_CHECK_MARGIN,
    DEFAULT_SIGMA,
    DEPTH_GAP,
    FORMAT_VERSION,
    MAX_OBJECTS,
    MIRRORED,
    PHRASES,
    RELATIONS,
    Expression,
    num_threads,
    parallel_enabled,
    rule_relations,
    set_parallel,
    simd_path,
)
from ._version import __version__
from .api import FRAMES, METHODS, describe, describe_all, describe_batch
from .dataset import annotate
from .detect import Detections
from .errors import (
    DetectorError,
    InputError,
    MissingExtraError,
    ModelError,
    ModelNotFoundError,
    RefexpError,
    SceneFileError,
)
from .listen import Clarification, Resolution, clarify, resolve, resolve_strict
from .model import Model
from .prepared import Scene
from .stream import Speaker

__all__ = [
    "COORD_TOLERANCE",
    "DEFAULT_CHECK_MARGIN",
    "DEFAULT_SIGMA",
    "DEPTH_GAP",
    "FORMAT_VERSION",
    "FRAMES",
    "MAX_OBJECTS",
    "METHODS",
    "MIRRORED",
    "PHRASES",
    "RELATIONS",
    "Clarification",
    "Detections",
    "DetectorError",
    "Expression",
    "InputError",
    "MissingExtraError",
    "Model",
    "ModelError",
    "ModelNotFoundError",
    "RefexpError",
    "Resolution",
    "Scene",
    "SceneFileError",
    "Speaker",
    "__version__",
    "annotate",
    "clarify",
    "convert_keras",
    "describe",
    "describe_all",
    "describe_batch",
    "num_threads",
    "parallel_enabled",
    "resolve",
    "resolve_strict",
    "rule_relations",
    "set_parallel",
    "simd_path",
]


def convert_keras(rpn_path: Any, rin_path: Any, out_path: Any = None) -> Model:
    """Convert the paper authors' Keras HDF5 networks (needs the ``convert`` extra: h5py).
    See :func:`refexp.keras.convert_keras`."""
    from .keras import convert_keras as _convert

    return _convert(rpn_path, rin_path, out_path)
