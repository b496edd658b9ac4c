"""Pictures of an expression: the image with every box and label, every object the words
mention highlighted (the target, each reference, and for a position the objects it is counted
among), and the words as a caption (Pillow, extra `viz`)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError, MissingExtraError

__all__ = ["PEER_COLOUR", "REFERENCE_COLOUR", "TARGET_COLOUR", "draw_expression"]

#: Outline colours (RGB): the target green, the references orange, the objects a position is
#: counted among ("the second cup from the left": the other cups) blue, the others grey.
TARGET_COLOUR = (0, 200, 0)
REFERENCE_COLOUR = (255, 140, 0)
PEER_COLOUR = (30, 120, 255)
OTHER_COLOUR = (170, 170, 170)


def draw_expression(
    image: Any,
    boxes: Any,
    labels: list[str],
    expression: Any,
    out: str | os.PathLike[str] | None = None,
    image_size: tuple[float, float] | None = None,
) -> Any:
    """Draws `expression` (a `refexp.Expression`) over `image` and returns the Pillow image;
    saves it to `out` when given. `image` is a path, a Pillow image, an array, or None for a
    white canvas of `image_size` (e.g. a scene file without a photo). `boxes` are xyxy in
    the image's pixels."""
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError as e:
        raise MissingExtraError("drawing", "viz") from e
    from .detect import load_image

    if image is None:
        w, h = (round(v) for v in (image_size or (640, 480)))
        im = Image.new("RGB", (w, h), (255, 255, 255))
    else:
        im = load_image(image).copy()
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(b) != len(labels):
        raise InputError(f"got {len(b)} boxes but {len(labels)} labels")
    w, h = im.size
    line = max(2, round(min(w, h) / 160))
    font = _font(ImageFont, max(12, round(min(w, h) / 28)))
    caption_h = round(font.size * 2.0) if hasattr(font, "size") else 30
    canvas = Image.new("RGB", (w, h + caption_h), (255, 255, 255))
    canvas.paste(im, (0, 0))
    draw = ImageDraw.Draw(canvas)
    target = expression.target
    refs = set(getattr(expression, "references", ()) or ())
    if expression.reference is not None:
        refs.add(expression.reference)
    peers: set[int] = set()
    if getattr(expression, "position", None) is not None:
        peers = {i for i, v in enumerate(labels) if v == labels[target] and i != target}
    colour_of = {i: PEER_COLOUR for i in peers} | {i: REFERENCE_COLOUR for i in refs}
    colour_of[target] = TARGET_COLOUR
    # The highlighted ones last, so they are drawn on top; the target at the very end.
    order = [i for i in range(len(b)) if i not in colour_of]
    order += [i for i in colour_of if i != target] + [target]
    for i in order:
        colour = colour_of.get(i, OTHER_COLOUR)
        width = line * 2 if i in colour_of else line
        x0, y0, x1, y1 = (float(v) for v in b[i])
        draw.rectangle([x0, y0, max(x0, x1), max(y0, y1)], outline=colour, width=width)
        tag = f"{i}: {labels[i]}"
        tx, ty = x0 + width, max(0.0, y0 - font.size - 2) if hasattr(font, "size") else y0
        box = draw.textbbox((tx, ty), tag, font=font)
        draw.rectangle(box, fill=colour)
        draw.text((tx, ty), tag, fill=(0, 0, 0) if i != target else (255, 255, 255), font=font)
    words = expression.text or "(no expression)"
    draw.text((line * 2, h + caption_h * 0.2), words, fill=(0, 0, 0), font=font)
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        canvas.save(out)
    return canvas


def _font(image_font: Any, size: int) -> Any:
    for name in ("DejaVuSans.ttf", "Arial.ttf", "LiberationSans-Regular.ttf"):
        try:
            return image_font.truetype(name, size)
        except OSError:
            continue
    try:
        return image_font.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        return image_font.load_default()
