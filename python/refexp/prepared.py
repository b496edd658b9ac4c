"""`Scene`: a scene checked and prepared once, for many calls.

A robot that describes several objects of one frame, or describes and then listens, pays the
conversion and checks of the boxes, the labels (interned into classes) and the image size
once: ``scene = refexp.Scene(boxes, labels, image_size=(640, 480))``, then
``scene.describe(t)``, ``scene.describe_all()``, ``scene.resolve(words)``. The answers are
those of `refexp.describe`, `refexp.describe_all` and `refexp.resolve` on the same input.
"""

from __future__ import annotations

from typing import Any

from . import _refexp
from ._convert import as_array
from ._refexp import DEFAULT_CHECK_MARGIN, DEFAULT_SIGMA, Expression
from .api import Names, _core, _unpack
from .listen import DEFAULT_MARGIN, Resolution, hear_prepared
from .model import Model

__all__ = ["Scene"]


class Scene:
    """A prepared scene (see the module docs). Arguments as for `refexp.describe`; ``boxes``
    may be a ``refexp.detect.Detections`` (then no labels). Immutable; safe to share across
    threads.

    Raises:
        InputError: malformed input, as `refexp.describe` reports it.
    """

    def __init__(
        self,
        boxes: Any,
        labels: Any = None,
        *,
        image_size: tuple[float, float] | None = None,
        box_format: str = "xyxy",
        names: Names = None,
        depth: Any = None,
    ) -> None:
        boxes, labels, _, image_size = _unpack(boxes, labels, None, image_size)
        self._core = _refexp.Scene(
            as_array(boxes),
            as_array(labels),
            image_size,
            box_format,
            names,
            None if depth is None else as_array(depth),
        )

    def __len__(self) -> int:
        return len(self._core)

    @property
    def labels(self) -> list[str]:
        """Every object's label, in display form."""
        return self._core.labels

    def describe(
        self,
        t: int,
        *,
        method: str = "checked",
        model: Model | None = None,
        threshold: float = 0.5,
        sigma: float = DEFAULT_SIGMA,
        margin: float = DEFAULT_CHECK_MARGIN,
        frame: str = "camera",
        personal: bool = False,
    ) -> Expression:
        """`refexp.describe` of object ``t``."""
        return self._core.describe(
            _core(model), t, (method, threshold, sigma, margin, frame, personal)
        )

    def describe_all(
        self,
        *,
        method: str = "checked",
        model: Model | None = None,
        threshold: float = 0.5,
        sigma: float = DEFAULT_SIGMA,
        margin: float = DEFAULT_CHECK_MARGIN,
        frame: str = "camera",
        personal: bool = False,
    ) -> list[Expression]:
        """`refexp.describe_all` of the scene."""
        return self._core.describe_all(
            _core(model), (method, threshold, sigma, margin, frame, personal)
        )

    def resolve(
        self,
        expression: Any,
        *,
        model: Model | None = None,
        sigma: float = DEFAULT_SIGMA,
        margin: float = DEFAULT_MARGIN,
        frame: str = "camera",
    ) -> Resolution:
        """`refexp.resolve` of ``expression`` in this scene."""
        judge = model if model is not None else Model.default()
        return hear_prepared(expression, self._core, judge, sigma, margin, frame)[1]
