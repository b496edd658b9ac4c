"""Fuzz the scene-file reader and `describe` on what it accepts, with atheris.

Every input must parse and describe, or raise a `refexp.RefexpError`; anything else is a
finding. Inputs are raw text half of the time, and otherwise JSON documents built from the
fuzzer's bytes in the shape of a scene file (numbers of every size and sign, NaN/inf, unicode
labels, wrong types, unknown keys).

    python fuzz/fuzz_scene.py -atheris_runs=1000000
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import atheris

with atheris.instrument_imports():
    import refexp
    from refexp.data.scene_file import parse_scene_text

SPECIAL = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    1e-45,
    1e38,
    3.5e38,
    -3.5e38,
    math.inf,
    -math.inf,
    math.nan,
    10**40,
]


def number(fdp: atheris.FuzzedDataProvider) -> Any:
    kind = fdp.ConsumeIntInRange(0, 4)
    if kind == 0:
        return SPECIAL[fdp.ConsumeIntInRange(0, len(SPECIAL) - 1)]
    if kind == 1:
        return fdp.ConsumeIntInRange(-(2**70), 2**70)
    if kind == 2:
        return fdp.ConsumeFloat()
    if kind == 3:
        return fdp.ConsumeProbability() * 2000 - 100
    return [None, True, "1", [], {}][fdp.ConsumeIntInRange(0, 4)]


def document(fdp: atheris.FuzzedDataProvider) -> Any:
    doc: dict[str, Any] = {}
    if fdp.ConsumeBool():
        doc["image_size"] = [number(fdp) for _ in range(fdp.ConsumeIntInRange(0, 3))]
    if fdp.ConsumeBool():
        doc["box_format"] = ["xyxy", "xywh", "cxcywh", "XYXY", "", 3][fdp.ConsumeIntInRange(0, 5)]
    objects = []
    for _ in range(fdp.ConsumeIntInRange(0, 12)):
        obj: dict[str, Any] = {
            "label": fdp.ConsumeUnicodeNoSurrogates(fdp.ConsumeIntInRange(0, 8)),
            "box": [number(fdp) for _ in range(fdp.ConsumeIntInRange(3, 5))],
        }
        if fdp.ConsumeIntInRange(0, 9) == 0:
            obj[fdp.ConsumeUnicodeNoSurrogates(4)] = 1
        objects.append(obj)
    doc["objects"] = objects
    if fdp.ConsumeIntInRange(0, 9) == 0:
        doc[fdp.ConsumeUnicodeNoSurrogates(5)] = None
    return doc


def one_input(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    if fdp.ConsumeBool():
        text = fdp.ConsumeUnicodeNoSurrogates(fdp.remaining_bytes())
    else:
        doc = document(fdp)
        text = json.dumps(doc, allow_nan=True)
    try:
        scene = parse_scene_text(text)
    except refexp.SceneFileError as e:
        assert str(e)
        return
    n = len(scene.labels)
    for method in ("learned", "krreg"):
        try:
            e = refexp.describe(
                scene.boxes, scene.labels, min(n - 1, 3), method=method, **scene.kwargs()
            )
        except refexp.InputError as err:
            assert str(err)
            return
        assert e.target == min(n - 1, 3)
        assert e.text == "" or e.text.startswith("the ")


if __name__ == "__main__":
    atheris.Setup(sys.argv, one_input)
    atheris.Fuzz()
