"""`Model`: the RPN and RIN networks, loaded from a refexp weights file (safetensors)."""

from __future__ import annotations

import hashlib
import os
import threading
import warnings
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any, Union

import numpy as np

from . import _refexp
from ._convert import as_array
from .errors import InputError, LearnedMethodWarning, ModelError, ModelNotFoundError
from .options import DEFAULT

__all__ = ["DEFAULT_MODEL_FILE", "Model", "compiled", "pairs", "rule_relations"]

#: Name of the bundled model inside the package's ``data`` folder.
DEFAULT_MODEL_FILE = "default.safetensors"

PathLike = Union[str, "os.PathLike[str]"]

_default: Model | None = None
_default_lock = threading.Lock()


class Model:
    """The paper's two networks: RPN (relation presence) and RIN (relation informativeness).

    Immutable once loaded, and safe to share across threads. ``Model(path)`` reads a refexp
    weights file (see ``docs/weights-format.md``); ``Model.default()`` is the bundled one.
    """

    __slots__ = ("_core", "_hash", "path")

    def __init__(self, path: PathLike) -> None:
        p = Path(path)
        if not p.exists():
            raise ModelNotFoundError(f"weights file {str(p)!r} does not exist")
        if not p.is_file():
            raise ModelError(f"weights file {str(p)!r} is not a regular file")
        self._core = _refexp.Model.load(str(p))
        self._hash: str | None = None
        self.path: Path | None = p

    @classmethod
    def _wrap(cls, core: _refexp.Model, path: Path | None = None) -> Model:
        m = cls.__new__(cls)
        m._core = core
        m._hash = None
        m.path = path
        return m

    @classmethod
    def from_bytes(cls, data: bytes) -> Model:
        """A model from the bytes of a weights file."""
        return cls._wrap(_refexp.Model.from_bytes(data))

    @classmethod
    def from_layers(
        cls,
        rpn: Sequence[tuple[Any, Any, str]],
        rin: Sequence[tuple[Any, Any, str]],
        metadata: dict[str, str] | None = None,
    ) -> Model:
        """A model from ``(weight, bias, activation)`` layers; weights are ``(out, in)`` as in
        torch. RPN maps 8 inputs to 6 (softmax last, or sigmoid for a multi-label RPN), RIN 14
        to 1 (sigmoid last). The metadata key ``rpn_output`` defaults to RPN's last activation;
        ``mirror="equivariant"`` declares (and has the engine check) mirror symmetry."""

        def prep(layers: Sequence[tuple[Any, Any, str]]) -> list[tuple[Any, Any, str]]:
            return [
                (
                    np.ascontiguousarray(as_array(w), dtype=np.float32),
                    np.ascontiguousarray(as_array(b), dtype=np.float32).reshape(-1),
                    str(a),
                )
                for w, b, a in layers
            ]

        meta = {str(k): str(v) for k, v in (metadata or {}).items()}
        if rpn:
            meta.setdefault("rpn_output", str(rpn[-1][2]))
        return cls._wrap(_refexp.Model.from_layers(prep(rpn), prep(rin), meta))

    @classmethod
    def default(cls) -> Model:
        """The model bundled with the package: multi-label, mirror-equivariant, trained on
        VRD and 2.5VRD (see docs/training.md)."""
        global _default
        if _default is not None:
            return _default
        with _default_lock:
            if _default is None:
                ref = resources.files("refexp") / "weights" / DEFAULT_MODEL_FILE
                if not ref.is_file():
                    raise ModelNotFoundError(
                        "this installation of refexp has no bundled default model "
                        f"(refexp/weights/{DEFAULT_MODEL_FILE}); load one with "
                        "refexp.Model('path/to/model.safetensors') and pass model=..., or "
                        "convert the paper authors' networks with `refexp convert-keras`"
                    )
                with resources.as_file(ref) as path:
                    _default = cls(path)
            return _default

    @property
    def metadata(self) -> dict[str, str]:
        """Metadata stored in the weights file (format, provenance, metrics, ...)."""
        return self._core.metadata

    @property
    def content_hash(self) -> str:
        """SHA-256 (hex) of what the networks compute: every layer's shape, weights, bias and
        activation, in order. Metadata and file names do not enter it, so two files holding
        the same networks have the same hash (the benchmark uses it to refuse self-judging)."""
        if self._hash is None:
            h = hashlib.sha256()
            for net in ("rpn", "rin"):
                for w, b, act in self.layers(net):
                    h.update(f"{net}:{w.shape}:{act};".encode())
                    h.update(np.ascontiguousarray(w, dtype="<f4").tobytes())
                    h.update(np.ascontiguousarray(b, dtype="<f4").tobytes())
            self._hash = h.hexdigest()
        return self._hash

    @property
    def provenance(self) -> str:
        """Where the model came from: its file, else its ``source`` metadata, else bytes."""
        if self.path is not None:
            return str(self.path)
        return self.metadata.get("source", "<bytes>")

    @property
    def multi_label(self) -> bool:
        """True for a multi-label RPN (one sigmoid per relation: several relations can pass
        T for one pair); False for the paper's softmax."""
        return self._core.multi_label

    @property
    def mirror_equivariant(self) -> bool:
        """True when mirroring a scene swaps left and right in what the networks say and
        changes nothing else (declared in the metadata, checked on load)."""
        return self._core.mirror_equivariant

    @property
    def layer_sizes(self) -> dict[str, list[int]]:
        """Layer widths, e.g. ``{"rpn": [8, 32, 16, 6], "rin": [14, 64, 16, 8, 1]}``."""
        return self._core.layer_sizes

    def layers(self, net: str) -> list[tuple[np.ndarray, np.ndarray, str]]:
        """The layers of ``net`` (``"rpn"`` or ``"rin"``): ``(weight (out, in), bias (out,),
        activation)`` in float32, e.g. to rebuild the network in torch."""
        return self._core.layers(net)

    def to_bytes(self, metadata: dict[str, str] | None = None) -> bytes:
        """The weights file's bytes, with ``metadata`` added to the model's own."""
        return self._core.to_bytes(metadata)

    def save(self, path: PathLike, metadata: dict[str, str] | None = None) -> Path:
        """Writes the model as a weights file."""
        p = Path(path)
        p.write_bytes(self.to_bytes(metadata))
        return p

    def presence(
        self,
        target_boxes: Any,
        reference_boxes: Any,
        *,
        image_size: tuple[float, float] | None = None,
        box_format: str = "xyxy",
    ) -> np.ndarray:
        """RPN: for M (target, reference) box pairs, the (M, 6) probabilities of
        ``refexp.RELATIONS``. Boxes follow the same conventions as ``describe``."""
        return self._core.presence(pairs(target_boxes, reference_boxes, image_size, box_format))

    def informativeness(
        self,
        target_boxes: Any,
        reference_boxes: Any,
        relations: Any,
        *,
        image_size: tuple[float, float] | None = None,
        box_format: str = "xyxy",
    ) -> np.ndarray:
        """RIN: for M (target, reference, relation) triples, the (M,) informativeness scores.
        ``relations`` holds indices into ``refexp.RELATIONS`` or their keys (``"left_of"``)."""
        rels = [_relation_index(r) for r in as_array(relations, keep_lists=True)]
        return self._core.informativeness(
            pairs(target_boxes, reference_boxes, image_size, box_format), rels
        )

    def __reduce__(self) -> tuple[Any, tuple[bytes, str | None]]:
        """Pickles by the weights file's bytes (and remembers the path it came from), for
        multiprocessing workers and Ray; the copy has the same ``content_hash``."""
        return (_from_state, (self.to_bytes(), None if self.path is None else str(self.path)))

    def __repr__(self) -> str:
        where = f"{str(self.path)!r}" if self.path is not None else "<bytes>"
        return f"Model({where}, layers={self.layer_sizes})"


def _from_state(data: bytes, path: str | None) -> Model:
    m = Model.from_bytes(data)
    m.path = None if path is None else Path(path)
    return m


def _relation_index(r: Any) -> int:
    if isinstance(r, str):
        try:
            return _refexp.RELATIONS.index(r)
        except ValueError:
            raise InputError(
                f"unknown relation {r!r}; expected one of {', '.join(_refexp.RELATIONS)}"
            ) from None
    if isinstance(r, (bool, np.bool_)):
        raise InputError("relations must be indices or relation keys, not bools")
    try:
        return int(r.__index__())
    except (AttributeError, TypeError):
        raise InputError(f"relations must be indices or relation keys, got {r!r}") from None


def default_core() -> _refexp.Model:
    """The bundled model's compiled networks (loaded on first use), for the default options
    (whose method never warns)."""
    d = _default
    return (d if d is not None else Model.default())._core


def compiled(model: Model | None, options: Any = None) -> _refexp.Model:
    """The compiled networks of ``model`` (default: the bundled model). Speaking with
    ``options`` whose method is ``"learned"`` on the bundled model warns once per process
    (`refexp.LearnedMethodWarning`; the compiled module keeps whether it was given)."""
    if model is None and _refexp.learned_warned():
        return default_core()  # the bundled model, whose warning was given
    m = model if model is not None else Model.default()
    # The default options' method is the checked one: no need to read it.
    if options is not None and options is not DEFAULT and options.method == "learned":
        _warn_learned(m)
    return m._core


def _warn_learned(m: Model) -> None:
    if _refexp.learned_warned():
        return
    if m.content_hash != Model.default().content_hash:
        # Never for these networks: the compiled module reads their learned calls from now.
        m._core.mark_not_bundled()
        return
    _refexp.set_learned_warned(True)
    warnings.warn(
        "method='learned' with the bundled model: the paper's method needs single-label "
        "relation networks like the paper's, and with the bundled multi-label ones an outside "
        "listener finds its words less often than the nearest object's (docs/evaluation.md). "
        "Use method='checked' (the default), or the paper's own networks "
        "(refexp convert-keras) for the paper's method.",
        LearnedMethodWarning,
        stacklevel=4,
    )


def pairs(
    target_boxes: Any, reference_boxes: Any, image_size: Any, box_format: str
) -> _refexp.Pairs:
    """(target, reference) box pairs, checked and encoded once."""
    return _refexp.Pairs(as_array(target_boxes), as_array(reference_boxes), image_size, box_format)


def rule_relations(
    target_boxes: Any,
    reference_boxes: Any,
    *,
    image_size: tuple[float, float] | None = None,
    box_format: str = "xyxy",
) -> np.ndarray:
    """The paper's geometric rules: (M, 6) booleans, whether each relation's rule holds for
    "target_boxes[k] REL reference_boxes[k]" (boxes as for `refexp.describe`)."""
    return pairs(target_boxes, reference_boxes, image_size, box_format).rule_relations()
