from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

import refexp

from _shared import required, shared_path


def need_shared(*parts: str) -> Path:
    """The shared file, or skip (fail under REFEXP_REQUIRE_SHARED=1) when it is absent."""
    p = shared_path(*parts)
    if p is None:
        msg = f"shared data {'/'.join(parts)} not found (set REFEXP_SHARED to the data share)"
        if required():
            pytest.fail(msg + " — REFEXP_REQUIRE_SHARED=1 makes this a failure")
        pytest.skip(msg)
    return p


def need_module(module: str) -> None:
    """Skip when an optional module is missing; fail instead under REFEXP_REQUIRE_EXTRAS=1
    (set by ``.ci/run``, whose test extra installs them all)."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        reason = f"{module} is not installed (pip install '.[test]')"
        if os.environ.get("REFEXP_REQUIRE_EXTRAS") == "1":
            pytest.fail(reason + " — REFEXP_REQUIRE_EXTRAS=1 makes this a failure")
        pytest.skip(reason, allow_module_level=True)


def random_layers(rng: np.random.Generator, sizes: list[int], last: str) -> list[tuple]:
    layers = []
    for k in range(len(sizes) - 1):
        act = last if k == len(sizes) - 2 else "relu"
        w = rng.normal(0, 1.2, size=(sizes[k + 1], sizes[k])).astype(np.float32)
        b = rng.normal(0, 0.3, size=sizes[k + 1]).astype(np.float32)
        layers.append((w, b, act))
    return layers


@pytest.fixture(scope="session")
def toy_model() -> refexp.Model:
    """A model with seeded random weights of the paper's sizes: needs no data."""
    rng = np.random.default_rng(2019)
    return refexp.Model.from_layers(
        random_layers(rng, [8, 32, 16, 6], "softmax"),
        random_layers(rng, [14, 64, 16, 8, 1], "sigmoid"),
        {"source": "tests: random weights"},
    )


@pytest.fixture(scope="session")
def keras_paths() -> tuple[Path, Path]:
    return (
        need_shared("models", "dogan2019", "RPN.hdf5"),
        need_shared("models", "dogan2019", "RIN.hdf5"),
    )


@pytest.fixture(scope="session")
def dogan_model(keras_paths: tuple[Path, Path]) -> refexp.Model:
    if not required():
        need_module("h5py")
    return refexp.convert_keras(*keras_paths)


AMBIGUOUS_SCENE = {
    # The offline detector's reference detections on ambiguous_scene.jpg (640x576).
    "boxes": [
        [437, 110, 527, 205],
        [9, 241, 123, 399],
        [500, 272, 592, 430],
        [142, 266, 218, 333],
        [75, 5, 183, 218],
        [261, 159, 422, 217],
    ],
    "labels": ["cup", "banana", "banana", "apple", "bottle", "scissors"],
    "image_size": (640, 576),
}
