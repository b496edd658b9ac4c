"""Large scenes and many threads.

* Time and peak memory of `describe` at N = 1,000 and 10,000 objects (the largest supported,
  `refexp.MAX_OBJECTS`) and of `describe_all` at 1,000 and 1,414 objects (the most within
  `refexp.MAX_PAIRS`), the refusal beyond, and the error one object past MAX_OBJECTS.
* Threads: 8 Python threads calling `describe` on one shared `Model`, against the same calls
  on one thread (the GIL is released, so the threads run in parallel on the cores there are).

    python benches/scale.py [--quick]
"""

from __future__ import annotations

import argparse
import resource
import threading
import time

import numpy as np

import refexp


def scene(n: int, seed: int = 0) -> tuple[np.ndarray, list[str]]:
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 0.95
    boxes = np.hstack([xy, xy + 0.005 + rng.random((n, 2)) * 0.04]).astype(np.float32)
    classes = [f"class{k}" for k in range(80)]
    return boxes, [classes[int(c)] for c in rng.integers(0, 80, n)]


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    model = refexp.Model.default()
    print(f"SIMD path {refexp.simd_path()}, pool of {refexp.num_threads()} threads")
    for n in (1000, 10_000):
        boxes, labels = scene(n)
        t0 = time.perf_counter()
        reps = 20 if n == 1000 else 3
        for k in range(reps):
            refexp.describe(boxes, labels, k, model=model)
        one = (time.perf_counter() - t0) / reps
        print(f"N={n:>6,}: describe {one * 1e3:8.2f} ms, peak RSS so far {peak_mib():.0f} MiB")
    for n in (1000, 1414, 10_000):
        boxes, labels = scene(n)
        t0 = time.perf_counter()
        try:
            refexp.describe_all(boxes, labels, model=model)
            said = "described"
        except refexp.InputError as e:
            said = f"refused ({str(e).split(',')[0]})"
        took = time.perf_counter() - t0
        print(f"N={n:>6,}: describe_all {took:8.3f} s, {said}, peak RSS {peak_mib():.0f} MiB")
    boxes, labels = scene(refexp.MAX_OBJECTS + 1)
    try:
        refexp.describe(boxes, labels, 0, model=model)
    except refexp.InputError as e:
        print(f"N={refexp.MAX_OBJECTS + 1:,}: InputError: {e}")

    items = [(*scene(200, s), s % 200) for s in range(25 if args.quick else 300)]

    def run(chunk: list[tuple[np.ndarray, list[str], int]]) -> None:
        for b, lab, t in chunk:
            refexp.describe(b, lab, t, model=model)

    sequential = parallel = float("inf")
    for _ in range(3):  # best of 3 each
        t0 = time.perf_counter()
        run(items * 8)
        sequential = min(sequential, time.perf_counter() - t0)
        threads = [threading.Thread(target=run, args=(items,)) for _ in range(8)]
        t0 = time.perf_counter()
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        parallel = min(parallel, time.perf_counter() - t0)
    print(
        f"8 threads x {len(items)} describe() (N=200): {parallel:.2f} s, one thread the same "
        f"{8 * len(items)} calls: {sequential:.2f} s, speed-up {sequential / parallel:.2f}x"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
