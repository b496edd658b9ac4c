"""Fuzz the weights loader (`refexp.Model.from_bytes`) with atheris.

Every input must load, or raise `refexp.ModelError`; anything else (another exception, a Rust
panic surfacing as `pyo3_runtime.PanicException`, a crash, a hang) is a finding. Inputs are
derived from a valid weights file by structured mutations: byte flips, truncation, edits of the
JSON header (lengths, dtypes, shapes, offsets, metadata), and random header length prefixes.

    python fuzz/fuzz_weights.py -atheris_runs=1000000      # the long run
"""

from __future__ import annotations

import json
import struct
import sys

import atheris

with atheris.instrument_imports():
    import numpy as np

    import refexp


def seed_bytes() -> bytes:
    rng = np.random.default_rng(0)

    def layers(sizes: list[int], last: str) -> list[tuple[np.ndarray, np.ndarray, str]]:
        return [
            (
                rng.normal(size=(o, i)).astype(np.float32),
                rng.normal(size=o).astype(np.float32),
                last if k == len(sizes) - 2 else "relu",
            )
            for k, (i, o) in enumerate(zip(sizes[:-1], sizes[1:]))
        ]

    model = refexp.Model.from_layers(
        layers([8, 32, 16, 6], "softmax"), layers([14, 64, 16, 8, 1], "sigmoid")
    )
    return model.to_bytes()


def split(seed: bytes) -> tuple[bytes, dict[str, object], bytes]:
    """(file, parsed JSON header, tensor bytes) of a seed."""
    length = struct.unpack("<Q", seed[:8])[0]
    return seed, json.loads(seed[8 : 8 + length]), seed[8 + length :]


# A softmax model with random weights, and the bundled one (multi-label, mirror-equivariant:
# its metadata reaches the sigmoid and mirror checks).
SEEDS = [split(seed_bytes()), split(refexp.Model.default().to_bytes())]
CHOICES = ["F32", "F16", "I64", "BOOL", "U8", "", None, 0, -1, 2**63, [], {}, "x" * 40]


def mutate_header(
    fdp: atheris.FuzzedDataProvider, seed: tuple[bytes, dict[str, object], bytes]
) -> bytes:
    header = json.loads(json.dumps(seed[1]))
    names = sorted(header)
    for _ in range(fdp.ConsumeIntInRange(1, 4)):
        name = names[fdp.ConsumeIntInRange(0, len(names) - 1)]
        entry = header[name]
        if name == "__metadata__":
            keys = [*sorted(entry), "extra"]
            key = keys[fdp.ConsumeIntInRange(0, len(keys) - 1)]
            entry[key] = fdp.ConsumeUnicodeNoSurrogates(fdp.ConsumeIntInRange(0, 60))
            continue
        field = ["dtype", "shape", "data_offsets"][fdp.ConsumeIntInRange(0, 2)]
        if fdp.ConsumeBool():
            entry[field] = CHOICES[fdp.ConsumeIntInRange(0, len(CHOICES) - 1)]
        elif field == "dtype":
            entry[field] = fdp.ConsumeUnicodeNoSurrogates(6)
        else:
            count = fdp.ConsumeIntInRange(0, 4)
            entry[field] = [fdp.ConsumeIntInRange(-2, 2**40) for _ in range(count)]
    text = json.dumps(header).encode()
    length = len(text)
    if fdp.ConsumeIntInRange(0, 7) == 0:
        length = fdp.ConsumeIntInRange(0, 2**64 - 1)
    return struct.pack("<Q", length) + text + seed[2]


def one_input(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    seed = SEEDS[fdp.ConsumeIntInRange(0, len(SEEDS) - 1)]
    mode = fdp.ConsumeIntInRange(0, 4)
    if mode == 0:
        blob = fdp.ConsumeBytes(fdp.remaining_bytes())
    elif mode == 1:
        blob = seed[0][: fdp.ConsumeIntInRange(0, len(seed[0]))]
    elif mode == 2:
        b = bytearray(seed[0])
        for _ in range(fdp.ConsumeIntInRange(1, 16)):
            b[fdp.ConsumeIntInRange(0, len(b) - 1)] = fdp.ConsumeIntInRange(0, 255)
        blob = bytes(b)
    else:
        blob = mutate_header(fdp, seed)
    try:
        model = refexp.Model.from_bytes(blob)
    except refexp.ModelError as e:
        assert str(e), "a ModelError must say what was wrong"
        return
    # It loaded: it must also work.
    out = model.presence([[0.1, 0.1, 0.3, 0.3]], [[0.5, 0.5, 0.9, 0.9]])
    assert out.shape == (1, 6)


if __name__ == "__main__":
    atheris.Setup(sys.argv, one_input)
    atheris.Fuzz()
