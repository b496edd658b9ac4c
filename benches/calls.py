"""Call-level timings of one install, for comparing two installs of refexp (an engine before
and after a change) run in turn on one machine.

Each row is the median and the mean of many calls from Python: ``describe`` (a new scene at
every call; the ``lists`` rows with the boxes as Python lists of floats), ``Scene.describe``
on scenes prepared once (a new scene at every call), the same with every target of a scene
in turn before the next (the thread's memory then keeps the scene's work from call to call),
for the checked and the learned method at N = 5, 20 and 100 objects, and ``describe_batch``
throughput on one thread.

    python benches/calls.py --json new_1.json          # with the install to measure
    python benches/calls.py --compare base_*.json -- new_*.json
    python benches/calls.py --ab BASE_DIR NEW_DIR --runs 10

Several runs of each, taken in turn (base, new, base, new, ...), are compared by the fastest
of them per row: a shared machine's slow spells only ever add time. ``--ab`` takes the turns
within one process, a row at a time, so that both installs meet the same spells: each
directory holds a ``refexp`` package (an unpacked wheel, a ``site-packages``), and each is
imported under a name of its own (``refexp_base``, ``refexp_new``).
"""

from __future__ import annotations

import argparse
import importlib
import json
import shutil
import statistics
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

from peers import scene  # the peers' scenes: about N/3 classes

import refexp


def timed(f: Callable[[int], Any], calls: int) -> tuple[float, float]:
    """Median and mean microseconds of f(0), ..., f(calls - 1)."""
    ts = []
    for k in range(calls):
        t0 = time.perf_counter_ns()
        f(k)
        ts.append(time.perf_counter_ns() - t0)
    return statistics.median(ts) / 1e3, statistics.fmean(ts) / 1e3


def size_rows(n: int, calls: int, refexp: ModuleType) -> dict[str, Callable[[], Any]]:
    """The rows of scenes of n objects, each a thunk giving its (median, mean)."""
    scenes = [scene(n, s) for s in range(20)]
    # The same boxes as Python lists of floats (a ROS message's, or plain Python code's).
    lists = [(b.tolist(), lab) for b, lab in scenes]
    prepared = [refexp.Scene(b, lab) for b, lab in scenes]
    out: dict[str, Callable[[], Any]] = {}
    for method in ("learned", "checked"):
        kw = {} if method == "checked" else {"method": method}

        def fresh(k: int, kw: dict[str, str] = kw) -> Any:
            b, lab = scenes[k % 20]
            return refexp.describe(b, lab, k % n, **kw)

        def from_lists(k: int, kw: dict[str, str] = kw) -> Any:
            b, lab = lists[k % 20]
            return refexp.describe(b, lab, k % n, **kw)

        def on_scene(k: int, kw: dict[str, str] = kw) -> Any:
            return prepared[k % 20].describe(k % n, **kw)

        def in_turn(k: int, kw: dict[str, str] = kw) -> Any:
            return prepared[(k // n) % 20].describe(k % n, **kw)

        for name, f in ((method, fresh), (method + " lists", from_lists),
                        ("Scene " + method, on_scene),
                        ("Scene in turn " + method, in_turn)):  # fmt: skip
            out[f"{name} N={n}"] = lambda f=f: list(timed(f, calls))
    return out


def rows(quick: bool, refexp: ModuleType = refexp) -> dict[str, Callable[[], Any]]:
    """Every row of one install, each a thunk giving its figure."""
    warnings.simplefilter("ignore")  # the learned method's warning on the bundled model
    refexp.set_parallel(False)
    out: dict[str, Callable[[], Any]] = {}
    for n in (5, 20, 100):
        out.update(size_rows(n, (2000 if n < 100 else 300) // (4 if quick else 1), refexp))
    items = [(*scene(20, s), s % 20) for s in range(250 if quick else 1000)]
    for method in ("learned", "checked"):
        kw = {} if method == "checked" else {"method": method}

        def batch(kw: dict[str, str] = kw) -> float:
            t0 = time.perf_counter()
            refexp.describe_batch(items, **kw)
            return len(items) / (time.perf_counter() - t0)

        out[f"describe_batch {method} N=20 (scenes/s)"] = batch
    return out


def measure(quick: bool) -> dict[str, Any]:
    return {k: f() for k, f in rows(quick).items()}


def in_turn(base_dir: str, new_dir: str, runs: int) -> None:
    """Both installs in one process, each row measured with one then the other (quick), in
    `runs` rounds; then compared."""
    tmp = Path(tempfile.mkdtemp())
    for name, d in (("refexp_base", base_dir), ("refexp_new", new_dir)):
        shutil.copytree(Path(d) / "refexp", tmp / name)
    sys.path.insert(0, str(tmp))
    try:
        installs = [rows(True, importlib.import_module(n)) for n in ("refexp_base", "refexp_new")]
        got: list[list[dict[str, Any]]] = [[{} for _ in range(runs)] for _ in installs]
        for r in range(runs):
            for key in installs[0]:
                for k, install in enumerate(installs):
                    got[k][r][key] = install[key]()
        compare(got[0], got[1])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def compare(base: list[dict[str, Any]], new: list[dict[str, Any]]) -> None:
    print("| call | median before | now | speed-up | mean before | now | speed-up |")
    print("|---|---|---|---|---|---|---|")
    for key, first in base[0].items():
        if isinstance(first, list):
            bm, nm = (min(r[key][0] for r in runs) for runs in (base, new))
            ba, na = (min(r[key][1] for r in runs) for runs in (base, new))
            print(
                f"| {key} | {bm:.1f} µs | {nm:.1f} µs | {bm / nm:.2f}x "
                f"| {ba:.1f} µs | {na:.1f} µs | {ba / na:.2f}x |"
            )
        else:
            b, m = (max(r[key] for r in runs) for runs in (base, new))
            print(f"| {key} | {b:,.0f} | {m:,.0f} | {m / b:.2f}x | | | |")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--json", help="write this install's timings here")
    p.add_argument("--quick", action="store_true", help="a quarter of the calls")
    p.add_argument(
        "--compare",
        nargs="+",
        metavar="FILE",
        help="the runs before, then '--', then the runs after: prints the table",
    )
    p.add_argument(
        "--ab",
        nargs=2,
        metavar=("BASE_DIR", "NEW_DIR"),
        help="two directories each holding a refexp package: measured in turn in this process",
    )
    p.add_argument("--runs", type=int, default=10, help="turns of --ab (quick runs each)")
    p.add_argument("after", nargs="*", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.ab:
        in_turn(*args.ab, args.runs)
        return 0
    if args.compare:
        load = lambda files: [json.load(open(f)) for f in files]  # noqa: E731
        compare(load(args.compare), load(args.after))
        return 0
    result = measure(args.quick)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    else:
        print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
