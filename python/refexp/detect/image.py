"""Images for the detectors: a path, a Pillow image or an array, as a Pillow RGB image."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, MissingExtraError

__all__ = ["load_image"]


def load_image(image: Any) -> Any:
    """A Pillow RGB image from a path, a Pillow image or an (H, W, 3) uint8 array."""
    try:
        from PIL import Image
    except ImportError as e:
        raise MissingExtraError("reading images", "detect") from e
    if isinstance(image, (str, os.PathLike)):
        p = Path(image)
        if not p.is_file():
            raise InputError(f"image file {str(p)!r} does not exist")
        try:
            with Image.open(p) as im:
                return im.convert("RGB")
        except OSError as e:
            raise InputError(f"cannot read image {str(p)!r}: {e}") from e
    if isinstance(image, np.ndarray):
        if image.ndim != 3 or image.shape[2] not in (3, 4):
            raise InputError(f"an image array must be (H, W, 3), got shape {image.shape}")
        return Image.fromarray(np.ascontiguousarray(image[:, :, :3]).astype(np.uint8))
    if hasattr(image, "convert"):
        return image.convert("RGB")
    raise InputError("image must be a path, a Pillow image or an (H, W, 3) array")
