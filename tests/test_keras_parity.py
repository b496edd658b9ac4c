"""The Rust engine against a layer-by-layer numpy forward pass of the authors' Keras HDF5
networks (BatchNorm unfolded, as Keras evaluates it at inference)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import refexp

from conftest import need_module

need_module("h5py")
import h5py  # noqa: E402

AUTHORS = ("left_of", "right_of", "at_bottom_of", "on_top_of", "behind", "in_front_of")


def keras_forward(path: Path, x: np.ndarray) -> np.ndarray:
    with h5py.File(path, "r") as f:
        layers = json.loads(f.attrs["model_config"])["config"]
        if isinstance(layers, dict):
            layers = layers["layers"]
        weights = f["model_weights"]
        for layer in layers:
            kind, name = layer["class_name"], layer["config"]["name"]
            g = weights[name][name] if name in weights and name in weights[name] else None
            if kind == "Dense":
                x = x @ g["kernel:0"][()] + g["bias:0"][()]
                act = layer["config"]["activation"]
                if act == "relu":
                    x = np.maximum(x, 0)
                elif act == "softmax":
                    e = np.exp(x - x.max(1, keepdims=True))
                    x = e / e.sum(1, keepdims=True)
                elif act == "sigmoid":
                    x = 1 / (1 + np.exp(-x))
            elif kind == "BatchNormalization":
                eps = layer["config"]["epsilon"]
                x = (x - g["moving_mean:0"][()]) / np.sqrt(g["moving_variance:0"][()] + eps)
                x = x * g["gamma:0"][()] + g["beta:0"][()]
    return x


def random_pairs(rng: np.random.Generator, m: int) -> tuple[np.ndarray, np.ndarray]:
    def boxes() -> np.ndarray:
        x, y = rng.uniform(0, 1, m), rng.uniform(0, 1, m)
        w, h = rng.uniform(0, 1, m) * (1 - x), rng.uniform(0, 1, m) * (1 - y)
        return np.stack([x, y, w, h], 1).astype(np.float32)

    return boxes(), boxes()


def test_rpn_parity(keras_paths: tuple[Path, Path], dogan_model: refexp.Model) -> None:
    t, r = random_pairs(np.random.default_rng(0), 10_000)
    theirs = keras_forward(keras_paths[0], np.concatenate([t, r], 1).astype(np.float64))
    perm = [AUTHORS.index(k) for k in refexp.RELATIONS]
    ours = dogan_model.presence(t, r, box_format="xywh")
    err = np.abs(ours - theirs[:, perm]).max()
    print(f"RPN max abs error over {len(t)} pairs: {err:.3g}")
    assert ours.shape == (10_000, 6)
    assert err < 1e-5


def test_rin_parity(keras_paths: tuple[Path, Path], dogan_model: refexp.Model) -> None:
    rng = np.random.default_rng(1)
    t, r = random_pairs(rng, 12_000)
    rel = rng.integers(0, 6, len(t))
    onehot = np.zeros((len(t), 6))
    onehot[np.arange(len(t)), [AUTHORS.index(refexp.RELATIONS[k]) for k in rel]] = 1
    theirs = keras_forward(keras_paths[1], np.concatenate([t, r, onehot], 1))[:, 0]
    ours = dogan_model.informativeness(t, r, rel, box_format="xywh")
    err = np.abs(ours - theirs).max()
    print(f"RIN max abs error over {len(t)} triples: {err:.3g}")
    assert err < 1e-5
    by_key = dogan_model.informativeness(
        t[:50], r[:50], [refexp.RELATIONS[k] for k in rel[:50]], box_format="xywh"
    )
    assert np.array_equal(by_key, ours[:50])


def test_converted_file_round_trips(keras_paths: tuple[Path, Path], tmp_path: Path) -> None:
    out = tmp_path / "dogan2019.safetensors"
    m = refexp.convert_keras(*keras_paths, out)
    again = refexp.Model(out)
    assert again.layer_sizes == {"rpn": [8, 32, 16, 6], "rin": [14, 64, 16, 8, 1]}
    assert "sha256:" in again.metadata["converted_from"]
    t, r = random_pairs(np.random.default_rng(5), 100)
    assert np.array_equal(
        m.presence(t, r, box_format="xywh"), again.presence(t, r, box_format="xywh")
    )


def test_the_converted_order_means_what_it_says(dogan_model: refexp.Model) -> None:
    """The remapped output order is checked by meaning, not by the permutation the converter
    uses: for each relation, a pair that clearly stands in it (in the authors' Visual Genome
    sense: "on top of" is a small box within a larger one's extent and above it, "behind" is
    higher in the image) gets its highest probability there."""
    pairs = {
        "right_of": ([0.7, 0.4, 0.1, 0.1], [0.05, 0.4, 0.1, 0.1]),
        "left_of": ([0.05, 0.4, 0.1, 0.1], [0.7, 0.4, 0.1, 0.1]),
        "on_top_of": ([0.45, 0.30, 0.1, 0.1], [0.3, 0.4, 0.4, 0.3]),
        "at_bottom_of": ([0.3, 0.4, 0.4, 0.3], [0.45, 0.30, 0.1, 0.1]),
        "in_front_of": ([0.4, 0.7, 0.2, 0.25], [0.42, 0.2, 0.16, 0.2]),
        "behind": ([0.42, 0.2, 0.16, 0.2], [0.4, 0.7, 0.2, 0.25]),
    }
    for relation, (t, r) in pairs.items():
        p = dogan_model.presence([t], [r], box_format="xywh")[0]
        assert refexp.RELATIONS[int(p.argmax())] == relation, (relation, p)
