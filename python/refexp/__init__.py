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

from typing import TYPE_CHECKING, Any

from ._refexp import (
    COORD_TOLERANCE,
    DEFAULT_LISTEN_LEAD,
    DEFAULT_MIN_LEAD,
    DEFAULT_SIGMA,
    DEFAULT_THRESHOLD,
    DEPTH_GAP,
    FORMAT_VERSION,
    MAX_OBJECTS,
    MAX_PAIRS,
    MIN_FIT,
    MIRRORED,
    PHRASES,
    RELATIONS,
    Expression,
    label_key,
    num_threads,
    parallel_enabled,
    set_parallel,
    simd_path,
)
from ._version import __version__
from .describe import FRAMES, METHODS, describe, describe_all, describe_batch
from .errors import (
    DetectorError,
    InputError,
    LearnedMethodWarning,
    MissingExtraError,
    ModelError,
    ModelNotFoundError,
    RefexpError,
    SceneFileError,
)
from .listen import Clarification, Resolution, clarify, resolve, resolve_strict
from .model import Model, rule_relations
from .options import Options
from .phrase import MAX_UTTERANCE_CHARS, Phrase, parse
from .scene import Scene
from .speaker import Speaker

if TYPE_CHECKING:
    from .data.annotate import annotate
    from .detect.types import Detections
    from .research.keras import convert_keras

#: The old name of DEFAULT_MIN_LEAD.
DEFAULT_CHECK_MARGIN = DEFAULT_MIN_LEAD

__all__ = [
    "COORD_TOLERANCE",
    "DEFAULT_CHECK_MARGIN",
    "DEFAULT_LISTEN_LEAD",
    "DEFAULT_MIN_LEAD",
    "DEFAULT_SIGMA",
    "DEFAULT_THRESHOLD",
    "DEPTH_GAP",
    "FORMAT_VERSION",
    "FRAMES",
    "MAX_OBJECTS",
    "MAX_PAIRS",
    "MAX_UTTERANCE_CHARS",
    "METHODS",
    "MIN_FIT",
    "MIRRORED",
    "PHRASES",
    "RELATIONS",
    "Clarification",
    "Detections",
    "DetectorError",
    "Expression",
    "InputError",
    "LearnedMethodWarning",
    "MissingExtraError",
    "Model",
    "ModelError",
    "ModelNotFoundError",
    "Options",
    "Phrase",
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
    "label_key",
    "num_threads",
    "parallel_enabled",
    "parse",
    "resolve",
    "resolve_strict",
    "rule_relations",
    "set_parallel",
    "simd_path",
]

#: Names loaded on first use, so that ``import refexp`` loads neither the detection front end
#: nor the dataset tools (nor anything they import).
_LAZY = {
    "annotate": ("refexp.data.annotate", "annotate"),
    "Detections": ("refexp.detect.types", "Detections"),
    "convert_keras": ("refexp.research.keras", "convert_keras"),
}


#: Subpackages loaded on first use (``refexp.detect.detect(...)`` works without an import).
_SUBPACKAGES = ("cli", "data", "detect", "research")


def __getattr__(name: str) -> Any:
    import importlib

    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    if name in _SUBPACKAGES:
        return importlib.import_module(f"refexp.{name}")
    raise AttributeError(f"module 'refexp' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
