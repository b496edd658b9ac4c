"""Type stub of the compiled core (``refexp._refexp``), checked by mypy.stubtest."""

from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "COORD_TOLERANCE",
    "DEFAULT_CHECK_MARGIN",
    "DEFAULT_SIGMA",
    "DEPTH_GAP",
    "FORMAT_VERSION",
    "MAX_OBJECTS",
    "MIRRORED",
    "PHRASES",
    "POSITION_GAP",
    "RELATIONS",
    "Coco",
    "Expression",
    "Model",
    "Scene",
    "Speaker",
    "_expression",
    "annotate_lines",
    "decide",
    "describe",
    "describe_all",
    "describe_batch",
    "num_threads",
    "parallel_enabled",
    "parse_scene",
    "rule_relations",
    "set_parallel",
    "simd_path",
]

RELATIONS: tuple[str, ...]
PHRASES: tuple[str, ...]
#: The relation each of RELATIONS becomes in a horizontally mirrored scene.
MIRRORED: tuple[str, ...]
FORMAT_VERSION: str
MAX_OBJECTS: int
COORD_TOLERANCE: float
DEFAULT_SIGMA: float
DEFAULT_CHECK_MARGIN: float
POSITION_GAP: float
DEPTH_GAP: float

#: (method, threshold, sigma, margin, frame, personal)
_Say = tuple[str, float, float, float, str, bool]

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
    def margin(self) -> float | None: ...
    @property
    def references(self) -> tuple[int, ...]: ...
    @property
    def position(self) -> tuple[str, int] | None: ...
    @property
    def frame(self) -> str: ...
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
    def from_bytes(data: bytes) -> Model: ...
    def to_bytes(self, metadata: dict[str, str] | None = None) -> bytes: ...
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
    def presence(
        self,
        target_boxes: Any,
        reference_boxes: Any,
        image_size: Any = None,
        box_format: str = "xyxy",
    ) -> npt.NDArray[np.float32]: ...
    def informativeness(
        self,
        target_boxes: Any,
        reference_boxes: Any,
        relations: list[int],
        image_size: Any = None,
        box_format: str = "xyxy",
    ) -> npt.NDArray[np.float32]: ...

def describe(
    model: Model,
    boxes: Any,
    labels: Any,
    target: Any,
    say: _Say,
    image_size: Any = None,
    box_format: str = "xyxy",
    names: Any = None,
    depth: Any = None,
) -> Expression: ...
def describe_all(
    model: Model,
    boxes: Any,
    labels: Any,
    say: _Say,
    image_size: Any = None,
    box_format: str = "xyxy",
    names: Any = None,
    depth: Any = None,
) -> list[Expression]: ...
def describe_batch(
    model: Model,
    scenes: Any,
    say: _Say,
    image_size: Any = None,
    box_format: str = "xyxy",
    names: Any = None,
) -> list[Expression]: ...

@final
class Coco:
    def __new__(cls, path: Any) -> Coco: ...
    def __len__(self) -> int: ...
    def lines(self, start: int, count: int) -> list[str]: ...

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
    def describe(self, model: Model, target: Any, say: _Say) -> Expression: ...
    def describe_all(self, model: Model, say: _Say) -> list[Expression]: ...
    def listen(
        self,
        model: Model | None,
        candidates: list[int],
        clauses: list[tuple[list[str], list[int]]],
        position: tuple[str, int] | None,
        sigma: float,
        margin: float,
        frame: str,
    ) -> tuple[int | None, float, float, list[tuple[int, float]]]: ...

@final
class Speaker:
    def __new__(
        cls,
        hold_margin: float,
        switch_after: int,
        better_by: float,
        min_iou: float,
        memory: int,
    ) -> Speaker: ...
    def describe(
        self,
        model: Model,
        boxes: Any,
        labels: Any,
        target: Any,
        say: _Say,
        track_ids: Any = None,
        image_size: Any = None,
        box_format: str = "xyxy",
        names: Any = None,
        depth: Any = None,
    ) -> Expression: ...
    def track_ids(self) -> list[int]: ...
    def reset(self) -> None: ...

def _expression(state: Any) -> Expression: ...
def parse_scene(
    text: str,
) -> tuple[
    list[tuple[float, float, float, float]],
    list[str],
    tuple[float, float] | None,
    str,
    list[int] | None,
    list[float] | None,
    str | None,
    str | None,
]: ...
def annotate_lines(
    model: Model, lines: list[str], say: _Say, targets: str
) -> tuple[dict[str, Any], list[tuple[int, str]]]: ...
def decide(
    scores: list[tuple[int, float]], margin: float
) -> tuple[int | None, float, float, list[tuple[int, float]]]: ...
def simd_path() -> str: ...
def rule_relations(
    target_boxes: Any,
    reference_boxes: Any,
    image_size: Any = None,
    box_format: str = "xyxy",
) -> npt.NDArray[np.bool_]: ...
def num_threads() -> int: ...
def set_parallel(enabled: bool) -> None: ...
def parallel_enabled() -> bool: ...
