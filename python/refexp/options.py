"""`Options`: every setting of a call in one frozen, validated value.

``refexp.Options(method="checked", threshold=0.5, sigma=0.3, min_lead=None, frame="camera",
personal=False, view="image")``; each setting is checked when the value is made, and an
error names it (``InputError: sigma must be a number, got str 'a'``). Every function takes
``options=`` and the same settings as keyword shortcuts: ``describe(..., min_lead=0.3)`` is
``describe(..., options=Options(min_lead=0.3))``, and shortcuts given beside ``options``
override it.

The settings:

* ``method``: ``"checked"`` (the default), ``"learned"`` (the paper) or ``"krreg"``;
* ``threshold``: RPN's presence threshold T (the paper: 0.5);
* ``sigma``: the soft listener's distance scale, in normalised image units (0.3);
* ``min_lead``: the lead ``(best - second) / best`` that counts as clear: the checked
  speaker's words must win the soft listener by it (default ``DEFAULT_MIN_LEAD``, 0.2); a
  listener (`refexp.resolve`) answers when the best object wins by it (default
  ``DEFAULT_LISTEN_LEAD``, 0.1). None means each role's default. ``margin=`` is its old
  name, still accepted with a ``DeprecationWarning``;
* ``frame``: ``"camera"`` or ``"facing"`` (a listener facing the camera);
* ``personal``: positions name the listener's sides ("the cup on your left");
* ``view``: ``"image"`` (the paper's reading: up in the image is "on top of") or ``"table"``
  (a camera looking down at a table: up in the image is farther away, said "behind", and
  the image's top and bottom are the back and the front).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any, TypedDict, Union

from ._refexp import OPTION_NAMES, Options
from .errors import InputError

__all__ = [
    "OPTION_NAMES",
    "SCENE_KEYS",
    "Keywords",
    "Names",
    "Options",
    "Settings",
    "split",
]

#: Class names for integer labels: a dict or a sequence mapping each id to a name.
Names = Union[Mapping[int, str], Sequence[str], None]

#: The keyword arguments that describe the scene (as for `refexp.describe`).
SCENE_KEYS = ("image_size", "box_format", "names", "depth")

#: The options of every call, made once.
DEFAULT = Options()


class Settings(TypedDict, total=False):
    """The settings, as keyword shortcuts."""

    method: str
    threshold: float
    sigma: float
    min_lead: float | None
    frame: str
    personal: bool
    view: str


class Keywords(Settings, total=False):
    """The scene's keyword arguments and the settings."""

    image_size: tuple[float, float] | None
    box_format: str
    names: Names
    depth: Any


def _deprecated(old: str, new: str) -> None:
    warnings.warn(
        f"{old}= is deprecated; use {new}= (the same setting)", DeprecationWarning, stacklevel=4
    )


def split(
    kwargs: Mapping[str, Any], options: Options | None, where: str, scene: bool = True
) -> tuple[Options, dict[str, Any]]:
    """The options of a call (``options``, with the keyword shortcuts applied) and its scene
    keyword arguments (when ``scene``); an unknown keyword is an `InputError` naming it."""
    base = DEFAULT if options is None else options
    if not isinstance(base, Options):
        raise InputError(f"options must be a refexp.Options, got {type(base).__name__}")
    if not kwargs:
        return base, {}
    found: dict[str, Any] = {}
    changes: dict[str, Any] = {}
    for k, v in kwargs.items():
        if scene and k in SCENE_KEYS:
            found[k] = v
        elif k in OPTION_NAMES:
            changes[k] = v
        elif k == "margin":
            _deprecated("margin", "min_lead")
            changes["min_lead"] = v
        else:
            known = (SCENE_KEYS if scene else ()) + OPTION_NAMES
            raise InputError(f"{where}() got an unknown argument {k!r}; known: {', '.join(known)}")
    return (base.replace(**changes) if changes else base), found
