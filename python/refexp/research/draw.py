"""Pictures of an expression: the image with every box and label, every object the words
mention highlighted (the target, each reference, and for a position the objects it is counted
among), and the words as a caption (Pillow, extra `viz`)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .._refexp import label_key
from ..errors import InputError, MissingExtraError

__all__ = [
    "PEER_COLOUR",
    "REFERENCE_COLOUR",
    "TARGET_COLOUR",
    "draw_expression",
    "tag_places",
]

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
    from ..detect import load_image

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
        key = label_key(labels[target])
        peers = {i for i, v in enumerate(labels) if label_key(v) == key and i != target}
    colour_of = {i: PEER_COLOUR for i in peers} | {i: REFERENCE_COLOUR for i in refs}
    colour_of[target] = TARGET_COLOUR
    # The highlighted ones last, so they are drawn on top; the target at the very end.
    order = [i for i in range(len(b)) if i not in colour_of]
    order += [i for i in colour_of if i != target] + [target]
    tags = {i: f"{i}: {labels[i]}" for i in order}
    sizes = {}
    for i, tag in tags.items():
        x0, y0, x1, y1 = draw.textbbox((0, 0), tag, font=font)
        sizes[i] = (x1 - x0, y1 - y0)
    places = tag_places(b, [sizes[i] for i in range(len(b))], order, (w, h))
    for i in order:
        colour = colour_of.get(i, OTHER_COLOUR)
        width = line * 2 if i in colour_of else line
        x0, y0, x1, y1 = (float(v) for v in b[i])
        draw.rectangle([x0, y0, max(x0, x1), max(y0, y1)], outline=colour, width=width)
    for i in order:
        colour = colour_of.get(i, OTHER_COLOUR)
        tx, ty, tx1, ty1 = places[i]
        draw.rectangle([tx, ty, tx1, ty1], fill=colour)
        ink = (0, 0, 0) if i != target else (255, 255, 255)
        draw.text((tx, ty), tags[i], fill=ink, font=font, anchor="lt")
    words = expression.text or "(no expression)"
    draw.text((line * 2, h + caption_h * 0.2), words, fill=(0, 0, 0), font=font)
    if out is not None:
        canvas.save(out)
    return canvas


def tag_places(
    boxes: Any, sizes: list[tuple[float, float]], order: list[int], image: tuple[float, float]
) -> dict[int, tuple[float, float, float, float]]:
    """Where each box's tag goes (x0, y0, x1, y1), so that no tag hides another: the first
    free place of, in turn, above the box's top-left corner, inside it, below it, above its
    right end; failing all, stacked above the last tried place until free. Tags are placed
    in ``order`` (the highlighted ones last, so they get the places nearest their boxes
    only when free)."""
    w_im, h_im = image
    placed: dict[int, tuple[float, float, float, float]] = {}

    def free(r: tuple[float, float, float, float]) -> bool:
        return all(r[2] <= q[0] or q[2] <= r[0] or r[3] <= q[1] or q[3] <= r[1]
                   for q in placed.values())  # fmt: skip

    for i in order:
        x0, y0, x1, y1 = (float(v) for v in boxes[i])
        tw, th = sizes[i]
        pad = 2.0
        tries = [
            (x0, y0 - th - pad),
            (x0 + pad, y0 + pad),
            (x0, y1 + pad),
            (x1 - tw, y0 - th - pad),
        ]
        spot = None
        for tx, ty in tries:
            tx = min(max(0.0, tx), max(0.0, w_im - tw))
            ty = min(max(0.0, ty), max(0.0, h_im - th))
            r = (tx, ty, tx + tw, ty + th)
            if free(r):
                spot = r
                break
        if spot is None:
            tx = min(max(0.0, x0), max(0.0, w_im - tw))
            ty = y0 + pad
            spot = (tx, ty, tx + tw, ty + th)
            while not free(spot):
                ty += th + pad
                spot = (tx, ty, tx + tw, ty + th)
        placed[i] = spot
    return placed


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
