"""The one error hierarchy of refexp, raised from Rust and Python alike.

``RefexpError`` is the root: ``except refexp.RefexpError`` catches everything refexp raises on
purpose. Value problems also subclass ``ValueError``.
"""

from __future__ import annotations

__all__ = [
    "DetectorError",
    "InputError",
    "LearnedMethodWarning",
    "MissingExtraError",
    "ModelError",
    "ModelNotFoundError",
    "RefexpError",
    "SceneFileError",
]


class RefexpError(Exception):
    """Root of every error refexp raises."""


class InputError(RefexpError, ValueError):
    """A scene or argument is malformed: shapes, NaN/inf, negative sizes, out-of-range boxes,
    an unknown target, mismatched lengths, bad labels. The message names what was wrong."""


class SceneFileError(InputError):
    """A scene file (JSON) is unreadable or does not follow the documented schema."""


class ModelError(RefexpError, ValueError):
    """A weights file is corrupt, of another format or version, or inconsistent."""


class ModelNotFoundError(RefexpError, FileNotFoundError):
    """A weights file does not exist (or the package has no bundled default model)."""


class DetectorError(RefexpError, RuntimeError):
    """A detector cannot run: its optional extra is missing, or its output has an unexpected
    layout."""


class MissingExtraError(RefexpError, ImportError):
    """An optional part of refexp needs a package that is not installed; the message names
    the extra that provides it (``pip install 'refexp[EXTRA]'``), also in ``.extra``."""

    def __init__(self, what: str, extra: str) -> None:
        self.extra = extra
        super().__init__(f"{what} needs the '{extra}' extra: pip install 'refexp[{extra}]'")


class LearnedMethodWarning(UserWarning):
    """``method="learned"`` (the paper's method) with the bundled model: its words are found
    by an outside listener far less often than the checked speaker's, and less often than
    naming the nearest object (docs/evaluation.md). Said once per process."""
