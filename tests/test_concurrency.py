"""describe_batch, threads, fork() and the instruction-set paths."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import refexp
from refexp import InputError

from conftest import need_module

ROOT = Path(__file__).resolve().parents[1]


def scenes(count: int, n: int, seed: int) -> list[tuple[np.ndarray, list[str], int]]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        xy = rng.uniform(0, 0.8, (n, 2))
        boxes = np.concatenate([xy, xy + rng.uniform(0.01, 0.2, (n, 2))], 1).astype(np.float32)
        labels = [["cup", "book", "plate", "cup"][i % 4] for i in range(n)]
        out.append((boxes, labels, k % n))
    return out


def test_describe_batch_equals_describe_one_by_one(toy_model: refexp.Model) -> None:
    # More scenes than the compiled module builds and describes at a time (32 per thread).
    items = scenes(100, 12, 1)
    batch = refexp.describe_batch(items, model=toy_model)
    assert batch == [refexp.describe(b, lab, t, model=toy_model) for b, lab, t in items]
    refexp.set_parallel(False)
    try:
        assert refexp.describe_batch(items, model=toy_model) == batch
    finally:
        refexp.set_parallel(True)
    assert refexp.describe_batch([], model=toy_model) == []
    # Items as lists, scenes from a generator, the last chunk partly filled.
    assert refexp.describe_batch(([*it] for it in items[:70]), model=toy_model) == batch[:70]
    krreg = refexp.describe_batch(items, model=toy_model, method="krreg")
    assert krreg[3] == refexp.describe(*items[3], model=toy_model, method="krreg")


def test_describe_batch_takes_torch_tensors_and_depth(toy_model: refexp.Model) -> None:
    need_module("torch")
    import torch

    items = scenes(5, 6, 4)
    depth = [np.linspace(1.0, 2.0, 6)] * 5
    want = [
        refexp.describe(b, lab, t, depth=d, model=toy_model) for (b, lab, t), d in zip(items, depth)
    ]
    tensors = [
        (torch.tensor(b, requires_grad=True), lab, torch.tensor(t), torch.tensor(d))
        for (b, lab, t), d in zip(items, depth)
    ]
    assert refexp.describe_batch(tensors, model=toy_model) == want


def test_describe_batch_names_the_bad_scene(toy_model: refexp.Model) -> None:
    items = scenes(3, 5, 2)
    bad = [items[0], (items[1][0][:, :3], items[1][1], 0)]
    with pytest.raises(InputError, match=r"scenes\[1\].*shape \(N, 4\)"):
        refexp.describe_batch(bad, model=toy_model)
    with pytest.raises(InputError, match=r"scenes\[0\].*out of range"):
        refexp.describe_batch([(items[0][0], items[0][1], 9)], model=toy_model)
    with pytest.raises(InputError, match=r"scenes\[0\] must be"):
        refexp.describe_batch([(items[0][0], items[0][1])], model=toy_model)  # type: ignore[list-item]
    with pytest.raises(InputError, match="sequence of"):
        refexp.describe_batch("abc", model=toy_model)  # type: ignore[arg-type]

    class Scenes(Mapping[str, Any]):
        def __getitem__(self, k: str) -> Any:
            return items[0]

        def __iter__(self) -> Iterator[str]:
            return iter(["a"])

        def __len__(self) -> int:
            return 1

    for not_a_sequence in ({"a": items[0]}, Scenes(), b"abc"):
        with pytest.raises(InputError, match="sequence of"):
            refexp.describe_batch(not_a_sequence, model=toy_model)  # type: ignore[arg-type]
    # A scene over the pair budget (one class of 1,415 objects) raises once every item has
    # been read: a malformed item after it is named first.
    big = (np.tile(items[0][0][:1], (1415, 1)), ["cup"] * 1415, 0)
    with pytest.raises(InputError, match="budget"):
        refexp.describe_batch([*items, big, *scenes(70, 5, 6)], model=toy_model)
    with pytest.raises(InputError, match=r"scenes\[74\] must be"):
        refexp.describe_batch([*items, big, *scenes(70, 5, 6), ()], model=toy_model)
    # A malformed scene is named even when it comes after a whole chunk of good ones.
    many = scenes(80, 5, 5)
    with pytest.raises(InputError, match=r"scenes\[75\] must be"):
        refexp.describe_batch([*many[:75], items[0][0]], model=toy_model)  # type: ignore[list-item]


def test_threads_share_one_model_and_agree_with_a_sequential_run(
    toy_model: refexp.Model,
) -> None:
    items = scenes(64, 30, 3)
    want = [refexp.describe(b, lab, t, model=toy_model) for b, lab, t in items]
    got: list[list[refexp.Expression]] = [[] for _ in range(8)]

    def work(k: int) -> None:
        got[k] = [refexp.describe(b, lab, t, model=toy_model) for b, lab, t in items]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert all(g == want for g in got)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="os.fork() is POSIX-only")
def test_describe_batch_after_fork_neither_hangs_nor_crashes() -> None:
    # The parent uses the pool first, so the child inherits a pool whose threads are gone.
    code = """
import os, sys, numpy as np, refexp
rng = np.random.default_rng(0)
items = []
for k in range(50):
    xy = rng.uniform(0, 0.8, (10, 2))
    b = np.concatenate([xy, xy + 0.1], 1)
    items.append((b, ["cup", "book"] * 5, k % 10))
want = refexp.describe_batch(items)
pid = os.fork()
if pid == 0:
    ok = refexp.describe_batch(items) == want
    os._exit(0 if ok else 3)
_, status = os.waitpid(pid, 0)
sys.exit(os.waitstatus_to_exitcode(status))
"""
    done = subprocess.run([sys.executable, "-c", code], timeout=60, capture_output=True)
    assert done.returncode == 0, done.stderr.decode()


def test_simd_path_is_reported_and_portable_agrees() -> None:
    assert refexp.simd_path() in ("avx512", "avx2", "portable")
    assert refexp.num_threads() >= 1
    # The portable path (no FMA) gives the same words, with scores within a few float32
    # roundings (measured: 1.2e-6 at most with the bundled model).
    code = """
import json, numpy as np, refexp
rng = np.random.default_rng(5)
out = []
for k in range(60):
    xy = rng.uniform(0, 0.8, (15, 2))
    b = np.concatenate([xy, xy + rng.uniform(0.01, 0.2, (15, 2))], 1)
    for e in refexp.describe_all(b, ["cup", "book", "plate"] * 5):
        out.append([e.text, e.presence, e.informativeness])
print(json.dumps([refexp.simd_path(), out]))
"""
    best = refexp.simd_path()
    if best == "portable":
        pytest.skip("this CPU has neither AVX2 nor AVX-512: only the portable path runs")
    runs = {}
    for path in ("portable", best):
        env = dict(os.environ, REFEXP_SIMD=path)
        done = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
        )
        assert done.returncode == 0, done.stderr
        import json

        name, rows = json.loads(done.stdout)
        runs[path] = (name, rows)
    # Each run used the path asked for: no silent fallback.
    assert runs["portable"][0] == "portable" and runs[best][0] == best
    a, b = runs["portable"][1], runs[best][1]
    assert [r[0] for r in a] == [r[0] for r in b]
    for (_, pa, ca), (_, pb, cb) in zip(a, b):
        if pa is not None:
            assert abs(pa - pb) <= 4e-6
        if ca is not None:
            assert abs(ca - cb) <= 4e-6


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
def test_short_soak_keeps_memory_and_file_handles_flat() -> None:
    # 100,000 calls here; `python benches/soak.py` runs the 10^6 of the documented figures.
    done = subprocess.run(
        [sys.executable, str(ROOT / "benches" / "soak.py"), "--calls", "100000"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "open file handles" in done.stdout
