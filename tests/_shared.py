"""The one place that locates the read-only data share (``../shared`` beside the checkout).

``REFEXP_SHARED`` overrides the location. When the share is absent, tests that need it skip
with a reason; with ``REFEXP_REQUIRE_SHARED=1`` (set by ``.ci/run``) they fail instead.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def shared_root() -> Path | None:
    """The data share, or None when it is not there."""
    root = Path(os.environ.get("REFEXP_SHARED", REPO.parent / "shared"))
    return root if root.is_dir() else None


def shared_path(*parts: str) -> Path | None:
    """A file or folder inside the share, or None when it is missing."""
    root = shared_root()
    if root is None:
        return None
    p = root.joinpath(*parts)
    return p if p.exists() else None


def required() -> bool:
    return os.environ.get("REFEXP_REQUIRE_SHARED", "") == "1"
