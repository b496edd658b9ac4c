"""Soak: many describe() calls on changing scenes in one process; resident memory and open file
handles must stay flat.

    python benches/soak.py                 # 10^6 calls (about half a minute)
    python benches/soak.py --calls 100000  # shorter

Prints RSS (from /proc/self/status) at the start, after a warm-up tenth of the calls and at
the end, the peak, and the open file handles; exits 1 when RSS grew by more than --max-growth
MiB after the warm-up or a file handle leaked.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import refexp


def rss_mib(field: str = "VmRSS") -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    return float("nan")


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--calls", type=int, default=1_000_000)
    ap.add_argument("--max-growth", type=float, default=2.0, help="MiB allowed after warm-up")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    classes = ["cup", "book", "bottle", "apple", "fork", "knife"]
    pool = []
    for _ in range(500):
        n = int(rng.integers(1, 60))
        xy = rng.random((n, 2)) * 0.9
        boxes = np.hstack([xy, xy + 0.02 + rng.random((n, 2)) * 0.1]).astype(np.float32)
        pool.append((boxes, [classes[int(c)] for c in rng.integers(0, 6, n)]))
    model = refexp.Model.default()
    start_rss, start_fds = rss_mib(), open_fds()
    warm = max(args.calls // 10, 1)
    t0 = time.perf_counter()
    for k in range(args.calls):
        boxes, labels = pool[k % len(pool)]
        # Change the scene a little every call: shift by a few thousandths.
        shifted = np.clip(boxes + np.float32((k % 7) * 1e-3), 0.0, 1.0)
        refexp.describe(
            shifted,
            labels,
            k % len(labels),
            model=model,
            method="krreg" if k % 10 == 0 else "learned",
        )
        if k + 1 == warm:
            warm_rss = rss_mib()
    end_rss, end_fds = rss_mib(), open_fds()
    took = time.perf_counter() - t0
    print(f"{args.calls:,} describe() calls in {took:.1f} s")
    print(
        f"RSS MiB: start {start_rss:.1f}, after warm-up {warm_rss:.1f}, end {end_rss:.1f}, "
        f"peak {rss_mib('VmHWM'):.1f}"
    )
    print(f"open file handles: start {start_fds}, end {end_fds}")
    ok = end_rss - warm_rss <= args.max_growth and end_fds <= start_fds
    if not ok:
        print("FAIL: memory or file handles grew", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
