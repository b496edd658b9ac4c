"""Weights files: round trip, and every corrupt / wrong-version / hostile file is refused with a
ModelError that says why (never a crash)."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

import refexp
from refexp import ModelError, ModelNotFoundError


def split(data: bytes) -> tuple[dict, bytes]:
    (n,) = struct.unpack("<Q", data[:8])
    return json.loads(data[8 : 8 + n]), data[8 + n :]


def join(header: dict, body: bytes) -> bytes:
    h = json.dumps(header).encode()
    return struct.pack("<Q", len(h)) + h + body


def test_save_load_round_trip(toy_model: refexp.Model, tmp_path: Path) -> None:
    p = toy_model.save(tmp_path / "m.safetensors", {"note": "hello"})
    m = refexp.Model(p)
    assert m.metadata["note"] == "hello" and m.metadata["format_version"] == "1"
    assert m.metadata["relations"] == ",".join(refexp.RELATIONS)
    t = np.random.default_rng(0).uniform(0, 0.5, (20, 4))
    assert np.array_equal(
        m.presence(t, t[::-1], box_format="xywh"),
        toy_model.presence(t, t[::-1], box_format="xywh"),
    )
    assert refexp.Model.from_bytes(p.read_bytes()).layer_sizes == m.layer_sizes


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ModelNotFoundError, match="does not exist"):
        refexp.Model(tmp_path / "nope.safetensors")


def mutate_meta(data: bytes, key: str, value: str | None) -> bytes:
    header, body = split(data)
    if value is None:
        header["__metadata__"].pop(key)
    else:
        header["__metadata__"][key] = value
    return join(header, body)


@pytest.mark.parametrize(
    ("key", "value", "msg"),
    [
        ("format_version", "2", "format_version"),
        ("format", "something-else", "format"),
        ("format", None, "missing"),
        ("relations", "left_of,right_of,on_top_of,at_bottom_of,in_front_of,behind", "relations"),
        ("input_encoding", "xyxy", "input_encoding"),
        ("rpn.activations", "relu,relu,sigmoid", "softmax"),
        ("rin.activations", "relu,gelu,relu,sigmoid", "gelu"),
    ],
)
def test_wrong_metadata(toy_model: refexp.Model, key: str, value: str | None, msg: str) -> None:
    with pytest.raises(ModelError, match=msg):
        refexp.Model.from_bytes(mutate_meta(toy_model.to_bytes(), key, value))


def test_wrong_tensors(toy_model: refexp.Model) -> None:
    header, body = split(toy_model.to_bytes())
    h = json.loads(json.dumps(header))
    h["rpn.0.weight"]["dtype"] = "F16"
    with pytest.raises(ModelError):
        refexp.Model.from_bytes(join(h, body))
    h = json.loads(json.dumps(header))
    h["rpn.0.weight"]["shape"] = [16, 16]  # same byte count, wrong chain
    with pytest.raises(ModelError, match="shape"):
        refexp.Model.from_bytes(join(h, body))
    h = json.loads(json.dumps(header))
    h["extra"] = {"dtype": "F32", "shape": [0], "data_offsets": [len(body), len(body)]}
    with pytest.raises(ModelError, match="unexpected tensors"):
        refexp.Model.from_bytes(join(h, body))
    lo = header["rin.0.bias"]["data_offsets"][0]
    nan = body[:lo] + struct.pack("<f", float("nan")) + body[lo + 4 :]
    with pytest.raises(ModelError, match="NaN"):
        refexp.Model.from_bytes(join(header, nan))


def test_corrupt_and_hostile_bytes(toy_model: refexp.Model, tmp_path: Path) -> None:
    good = toy_model.to_bytes()
    for bad in (
        b"",
        b"\x00" * 7,
        good[:-1],
        good[: len(good) // 2],
        b"GIF89a" + good,
        struct.pack("<Q", 2**62) + b"{}",  # claims an enormous header
        struct.pack("<Q", 10**8 - 1) + b"{",  # large but truncated
        struct.pack("<Q", 2) + b"[]",
        join({"__metadata__": {"format": "refexp-weights"}}, b""),
    ):
        with pytest.raises(ModelError):
            refexp.Model.from_bytes(bad)
    p = tmp_path / "bad.safetensors"
    p.write_bytes(good[:100])
    with pytest.raises(ModelError, match=str(p.name)):
        refexp.Model(p)


def test_from_layers_validates(toy_model: refexp.Model) -> None:
    w = np.zeros((6, 8), np.float32)
    b = np.zeros(6, np.float32)
    rin = [(np.zeros((1, 14), np.float32), np.zeros(1, np.float32), "sigmoid")]
    refexp.Model.from_layers([(w, b, "softmax")], rin)
    with pytest.raises(ModelError, match="RPN must map 8 inputs to 6"):
        refexp.Model.from_layers([(np.zeros((6, 9), np.float32), b, "softmax")], rin)
    with pytest.raises(ModelError, match="unknown activation"):
        refexp.Model.from_layers([(w, b, "swish")], rin)


def test_non_regular_files_are_refused_without_reading_them(tmp_path: Path) -> None:
    import os

    fifo = tmp_path / "weights.fifo"
    os.mkfifo(fifo)  # opening it for reading would block forever
    with pytest.raises(refexp.ModelError, match="not a regular file"):
        refexp.Model(fifo)
    with pytest.raises(refexp.ModelError, match="not a regular file"):
        refexp.Model("/dev/zero")
    with pytest.raises(refexp.ModelError, match="not a regular file"):
        refexp._refexp.Model.load("/dev/zero")
    with pytest.raises(refexp.ModelNotFoundError, match="does not exist"):
        refexp.Model(tmp_path / "missing.safetensors")
