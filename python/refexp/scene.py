"""`Scene`: a scene checked and prepared once, for many calls.

A robot that describes several objects of one frame, or describes and then listens, pays the
conversion and checks of the boxes, the labels (interned into classes) and the image size
once: ``scene = refexp.Scene(boxes, labels, image_size=(640, 480))``, then
``scene.describe(target)``, ``scene.describe_all()``, ``scene.resolve(words)``. The answers
are those of `refexp.describe`, `refexp.describe_all` and `refexp.resolve` on the same input.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from . import _refexp
from . import model as _model
from ._convert import scene_args, unpack
from ._refexp import Expression
from .listen import Resolution, hear
from .model import Model, compiled
from .options import Names, Options, split

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from .options import Settings

__all__ = ["Scene"]


class Scene:
    """A prepared scene (see the module docs). The scene's arguments as for
    `refexp.describe`; ``boxes`` may be a `refexp.Detections` (then no labels). Immutable;
    safe to share across threads. The settings belong to each call.

    Raises:
        InputError: malformed input, as `refexp.describe` reports it.
    """

    __slots__ = ("_core",)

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
        scene = {"image_size": image_size, "box_format": box_format, "names": names}
        boxes, labels, _ = unpack(boxes, labels, None, scene)
        self._core = _refexp.Scene(*scene_args(boxes, labels, {**scene, "depth": depth}))

    def __len__(self) -> int:
        return len(self._core)

    @property
    def labels(self) -> list[str]:
        """Every object's label as said (its own spelling, in display form)."""
        return self._core.labels

    def describe(
        self,
        target: int,
        *,
        model: Model | None = None,
        options: Options | None = None,
        **settings: Unpack[Settings],
    ) -> Expression:
        """`refexp.describe` of object ``target``."""
        # The settings as keywords alone or one `Options` are read by the compiled module
        # (`refexp.describe`'s way); any other call is looked at below.
        e = self._core.describe_plain(
            _model._default if model is None else model, options, target, settings
        )
        if e is not None:
            return e
        opts, _ = split(settings, options, "Scene.describe", scene=False)
        return self._core.describe(compiled(model, opts), target, opts)

    def describe_all(
        self, *, model: Model | None = None, options: Options | None = None, **settings: Any
    ) -> list[Expression]:
        """`refexp.describe_all` of the scene (settings as for `describe`)."""
        opts, _ = split(settings, options, "Scene.describe_all", scene=False)
        return self._core.describe_all(compiled(model, opts), opts)

    def resolve(
        self, words: Any, *, model: Model | None = None, options: Options | None = None,
        said_by: str | None = None, **settings: Any,
    ) -> Resolution:  # fmt: skip
        """`refexp.resolve` of ``words`` in this scene (settings as for `describe`)."""
        opts, _ = split(settings, options, "Scene.resolve", scene=False)
        judge = model if model is not None else Model.default()
        return hear(words, self._core, judge, opts, said_by)

    def resolve_strict(
        self, words: Any, *, options: Options | None = None, said_by: str | None = None,
        **settings: Any,
    ) -> Resolution:  # fmt: skip
        """`refexp.resolve_strict` of ``words`` in this scene."""
        opts, _ = split(settings, options, "Scene.resolve_strict", scene=False)
        return hear(words, self._core, None, opts, said_by)
