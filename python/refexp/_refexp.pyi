"""Type stub of the compiled core (``refexp._refexp``), checked by mypy.stubtest."""

from collections.abc import Mapping
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "COORD_TOLERANCE",
    "DEFAULT_LISTEN_LEAD",
    "DEFAULT_MIN_LEAD",
    "DEFAULT_SIGMA",
    "DEFAULT_THRESHOLD",
    "DEPTH_GAP",
    "FORMAT_VERSION",
    "MAX_OBJECTS",
    "MAX_PAIRS",
    "MAX_SCENE_BYTES",
    "MAX_UTTERANCE_CHARS",
    "MIN_FIT",
    "MIRRORED",
    "OPTION_NAMES",
    "PHRASES",
    "POSITION_GAP",
    "RELATIONS",
    "Coco",
    "Expression",
    "Model",
    "Options",
    "Pairs",
    "Scene",
    "Speaker",
    "_expression",
    "_options",
    "annotate_lines",
    "decide",
    "describe",
    "describe_batch",
    "describe_plain",
    "label_key",
    "learned_warned",
    "lexicon",
    "normalise_text",
    "num_threads",
    "parallel_enabled",
    "parse_scene",
    "parse_words",
    "read_scene",
    "set_learned_warned",
    "set_parallel",
    "simd_path",
]

RELATIONS: tuple[str, ...]
PHRASES: tuple[str, ...]
#: The relation each of RELATIONS becomes in a horizontally mirrored scene.
MIRRORED: tuple[str, ...]
OPTION_NAMES: tuple[str, ...]
FORMAT_VERSION: str
MAX_OBJECTS: int
MAX_PAIRS: int
MAX_SCENE_BYTES: int
MAX_UTTERANCE_CHARS: int
COORD_TOLERANCE: float
DEFAULT_THRESHOLD: float
DEFAULT_SIGMA: float
DEFAULT_MIN_LEAD: float
DEFAULT_LISTEN_LEAD: float
POSITION_GAP: float
MIN_FIT: float
DEPTH_GAP: float

#: (referent, best score, lead, scores per candidate, whether anything fits)
_Heard = tuple[int | None, float, float, list[tuple[int, float]], bool]
#: A scene file's fields.
_SceneFields = tuple[
    list[tuple[float, float, float, float]],
    list[str],
    tuple[float, float] | None,
    str,
    list[int] | None,
    list[float] | None,
    str | None,
    str | None,
    list[str] | None,
]

@final
class Options:
    def __new__(
        cls,
        *,
        method: str | None = None,
        threshold: float | None = None,
        sigma: float | None = None,
        min_lead: float | None = None,
        frame: str | None = None,
        personal: bool | None = None,
        view: str | None = None,
    ) -> Options: ...
    def replace(self, **changes: Any) -> Options: ...
    @property
    def method(self) -> str: ...
    @property
    def threshold(self) -> float: ...
    @property
    def sigma(self) -> float: ...
    @property
    def min_lead(self) -> float | None: ...
    @property
    def frame(self) -> str: ...
    @property
    def personal(self) -> bool: ...
    @property
    def view(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    def __hash__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class Expression:
    @property
    def text(self) -> str: ...
    @property
    def target(self) -> int: ...
    @property
    def target_label(self) -> str: ...
    @property
    def relation(self) -> str | None: ...
    @property
    def relations(self) -> tuple[str, ...]: ...
    @property
    def reference(self) -> int | None: ...
    @property
    def reference_label(self) -> str | None: ...
    @property
    def presence(self) -> float | None: ...
    @property
    def informativeness(self) -> float | None: ...
    @property
    def unique(self) -> bool: ...
    @property
    def found(self) -> bool: ...
    @property
    def method(self) -> str: ...
    @property
    def form(self) -> str: ...
    @property
    def lead(self) -> float | None: ...
    @property
    def margin(self) -> float | None: ...
    @property
    def references(self) -> tuple[int, ...]: ...
    @property
    def position(self) -> tuple[str, int] | None: ...
    @property
    def frame(self) -> str: ...
    @property
    def personal(self) -> bool: ...
    @property
    def view(self) -> str: ...
    @property
    def continuity(self) -> str | None: ...
    @property
    def kept(self) -> bool | None: ...
    def to_dict(self) -> dict[str, Any]: ...
    def __hash__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, tuple[Any]]: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class Model:
    @staticmethod
    def load(path: str) -> Model: ...
    @staticmethod
    def from_layers(
        rpn: list[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], str]],
        rin: list[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], str]],
        metadata: dict[str, str] | None = None,
    ) -> Model: ...
    @staticmethod
    def from_bytes(data: Any) -> Model: ...
    def to_bytes(self, metadata: dict[str, str] | None = None) -> bytes: ...
    def mark_not_bundled(self) -> None: ...
    @property
    def multi_label(self) -> bool: ...
    @property
    def mirror_equivariant(self) -> bool: ...
    @property
    def metadata(self) -> dict[str, str]: ...
    @property
    def layer_sizes(self) -> dict[str, list[int]]: ...
    def layers(
        self, net: str
    ) -> list[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], str]]: ...
    def presence(self, pairs: Pairs) -> npt.NDArray[np.float32]: ...
    def informativeness(self, pairs: Pairs, relations: list[int]) -> npt.NDArray[np.float32]: ...

@final
class Pairs:
    def __new__(
        cls,
        target_boxes: Any,
        reference_boxes: Any,
        image_size: Any = None,
        box_format: str = "xyxy",
    ) -> Pairs: ...
    def __len__(self) -> int: ...
    def rule_relations(self) -> npt.NDArray[np.bool_]: ...

def describe(
    model: Model,
    boxes: Any,
    labels: Any,
    target: Any,
    options: Options,
    image_size: Any = None,
    box_format: str = "xyxy",
    names: Any = None,
    depth: Any = None,
) -> Expression: ...
def describe_plain(
    model: Any,
    options: Any,
    boxes: Any,
    labels: Any,
    target: Any,
    settings: Mapping[str, object],
) -> Expression | None: ...
def learned_warned() -> bool: ...
def set_learned_warned(given: bool) -> None: ...
def describe_batch(
    model: Model,
    scenes: Any,
    options: Options,
    image_size: Any = None,
    box_format: str = "xyxy",
    names: Any = None,
    convert: Any = None,
) -> list[Expression]: ...

@final
class Coco:
    def __new__(cls, path: Any) -> Coco: ...
    @staticmethod
    def from_text(text: str) -> Coco: ...
    def __len__(self) -> int: ...
    def lines(self, start: int, count: int) -> list[str]: ...
    def find(self, id: str) -> int | None: ...
    def image_ids(self) -> list[str]: ...
    def image(self, k: int) -> tuple[tuple[float, float], str | None]: ...
    def objects(
        self, k: int
    ) -> tuple[
        list[str], list[tuple[float, float, float, float]], list[float], list[str | None]
    ]: ...

@final
class Scene:
    def __new__(
        cls,
        boxes: Any,
        labels: Any,
        image_size: Any = None,
        box_format: str = "xyxy",
        names: Any = None,
        depth: Any = None,
    ) -> Scene: ...
    def __len__(self) -> int: ...
    @property
    def labels(self) -> list[str]: ...
    @property
    def keys(self) -> list[str]: ...
    def describe(self, model: Model, target: Any, options: Options) -> Expression: ...
    def describe_plain(
        self, model: Any, options: Any, target: Any, settings: Mapping[str, object]
    ) -> Expression | None: ...
    def describe_all(self, model: Model, options: Options) -> list[Expression]: ...
    def resolve(
        self,
        model: Model | None,
        words: str | bytes | Expression,
        options: Options,
        voice: str | None = None,
    ) -> dict[str, Any]: ...

@final
class Speaker:
    def __new__(
        cls,
        hold_lead: Any,
        switch_after: Any,
        better_by: Any,
        min_iou: Any,
        memory: Any,
    ) -> Speaker: ...
    def describe(
        self,
        model: Model,
        scene: Scene,
        target: Any,
        options: Options,
        track_ids: Any = None,
        frame_id: str | None = None,
        target_track: Any = None,
    ) -> Expression: ...
    def track_ids(self) -> list[int]: ...
    def reset(self) -> None: ...

def _expression(state: str) -> Expression: ...
def _options(settings: dict[str, Any]) -> Options: ...
def parse_scene(text: str) -> _SceneFields: ...
def read_scene(path: Any) -> _SceneFields: ...
def annotate_lines(
    model: Model, lines: list[str], options: Options, targets: str
) -> tuple[dict[str, Any], list[tuple[int, str]]]: ...
def decide(scores: list[tuple[int, float]], min_lead: float) -> _Heard: ...
def parse_words(text: str, keys: list[str]) -> tuple[str, bool, bool, list[str], bool]: ...
def label_key(label: str) -> str: ...
def lexicon() -> dict[str, list[str]]: ...
def normalise_text(text: str) -> str: ...
def simd_path() -> str: ...
def num_threads() -> int: ...
def set_parallel(enabled: bool) -> None: ...
def parallel_enabled() -> bool: ...
