"""Convert the paper authors' Keras 2.2 HDF5 networks (RPN.hdf5, RIN.hdf5) into refexp's
weights format. Needs h5py (the ``convert`` extra); no TensorFlow.

* Each BatchNormalization (inference form: an affine map) is folded into the Dense layer that
  follows it; Dropout is dropped.
* The authors' output / one-hot order differs from the paper's (see ``AUTHORS_ORDER``); RPN's
  output rows and RIN's one-hot input columns are permuted into ``refexp.RELATIONS`` order.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from .. import _refexp
from ..errors import ModelError, ModelNotFoundError
from ..model import Model

__all__ = ["AUTHORS_ORDER", "convert_keras", "read_keras_sequential"]

#: The relation each output (RPN) / one-hot position (RIN) of the authors' networks stands for,
#: inferred by probing their weights and checked against their published study outputs.
AUTHORS_ORDER = ("left_of", "right_of", "at_bottom_of", "on_top_of", "behind", "in_front_of")

Layer = tuple[np.ndarray, np.ndarray, str]


def read_keras_sequential(path: Any) -> list[dict[str, Any]]:
    """The layers of a Keras Sequential HDF5 file: ``[{"class_name", "config", "weights"}]``
    with ``weights`` a dict from short weight name (``kernel``, ``gamma``, ...) to array."""
    import h5py

    p = Path(path)
    if not p.is_file():
        raise ModelNotFoundError(f"Keras file {str(p)!r} does not exist")
    try:
        with h5py.File(p, "r") as f:
            cfg = json.loads(_text(f.attrs["model_config"]))
            layers = cfg["config"]
            if isinstance(layers, dict):
                layers = layers["layers"]
            group = f["model_weights"]
            out = []
            for layer in layers:
                name = layer["config"]["name"]
                weights: dict[str, np.ndarray] = {}
                if name in group:
                    g = group[name]
                    for wn in g.attrs.get("weight_names", []):
                        wn = _text(wn)
                        short = wn.split("/")[-1].split(":")[0]
                        weights[short] = np.asarray(g[wn], dtype=np.float64)
                out.append(
                    {
                        "class_name": layer["class_name"],
                        "config": layer["config"],
                        "weights": weights,
                    }
                )
            return out
    except (OSError, KeyError, ValueError, TypeError) as e:
        raise ModelError(f"{p}: not a Keras Sequential HDF5 model ({e})") from e


def _text(v: Any) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def fold_sequential(layers: list[dict[str, Any]], source: str) -> list[Layer]:
    """Dense layers in torch layout ``(out, in)`` with every BatchNormalization folded into the
    next Dense: BN(x) = a * x + c, so W'(in, out) = a[:, None] * W and b' = b + c @ W."""
    dense: list[Layer] = []
    pending: tuple[np.ndarray, np.ndarray] | None = None
    for layer in layers:
        kind, cfg, w = layer["class_name"], layer["config"], layer["weights"]
        if kind == "Dense":
            kernel, bias = w["kernel"], w.get("bias", np.zeros(w["kernel"].shape[1]))
            if pending is not None:
                a, c = pending
                bias = bias + c @ kernel
                kernel = a[:, None] * kernel
                pending = None
            act = {"linear": "identity"}.get(cfg.get("activation", "linear"), cfg["activation"])
            dense.append((kernel.T.astype(np.float32), bias.astype(np.float32), act))
        elif kind == "BatchNormalization":
            eps = float(cfg.get("epsilon", 1e-3))
            mean, var = w["moving_mean"], w["moving_variance"]
            gamma = w.get("gamma", np.ones_like(mean))
            beta = w.get("beta", np.zeros_like(mean))
            a = gamma / np.sqrt(var + eps)
            c = beta - a * mean
            if pending is not None:  # two BNs in a row compose
                a0, c0 = pending
                a, c = a * a0, a * c0 + c
            pending = (a, c)
        elif kind in ("Dropout", "InputLayer"):
            continue
        else:
            raise ModelError(f"{source}: unsupported Keras layer {kind!r}")
    if pending is not None:
        raise ModelError(f"{source}: a BatchNormalization after the last Dense is not supported")
    return dense


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def convert_keras(rpn_path: Any, rin_path: Any, out_path: Any = None) -> Model:
    """Read the authors' RPN and RIN, fold, remap to ``refexp.RELATIONS``, and return the
    model; with ``out_path`` also write it as a refexp weights file."""
    rpn_p, rin_p = Path(rpn_path), Path(rin_path)
    rpn = fold_sequential(read_keras_sequential(rpn_p), str(rpn_p))
    rin = fold_sequential(read_keras_sequential(rin_p), str(rin_p))
    perm = [AUTHORS_ORDER.index(k) for k in _refexp.RELATIONS]  # ours[i] = theirs[perm[i]]
    w, b, act = rpn[-1]
    rpn[-1] = (w[perm], b[perm], act)
    w0, b0, act0 = rin[0]
    if w0.shape[1] != 14:
        raise ModelError(f"{rin_p}: RIN takes {w0.shape[1]} inputs, expected 14")
    cols = list(range(8)) + [8 + i for i in perm]
    rin[0] = (np.ascontiguousarray(w0[:, cols]), b0, act0)
    meta = {
        "source": "Dogan, Kalkan & Leite (IROS 2019), authors' Keras models (Visual Genome)",
        "converted_from": (
            f"{rpn_p.name} sha256:{_sha256(rpn_p)}; {rin_p.name} sha256:{_sha256(rin_p)}"
        ),
        "converter": "refexp.keras.convert_keras (BatchNorm folded, outputs remapped)",
        "authors_order": ",".join(AUTHORS_ORDER),
    }
    model = Model.from_layers(rpn, rin, meta)
    if out_path is not None:
        model.save(out_path)
        model.path = Path(out_path)
    return model
