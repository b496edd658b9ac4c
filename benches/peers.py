"""Latency of one ``describe()`` against its peers, on the same scenes, in one run.

The peers run the same algorithm (the paper's learned method for one target, on the bundled
model's weights):

* ``torch naive``: one torch forward per pair and per candidate, as the authors' code does;
* ``torch batched``: every needed pair in one RPN forward, every candidate in one RIN forward;
* ``numpy batched``: the same with numpy;
* ``refexp``: ``refexp.describe(method="learned")`` with numpy input, and with the boxes as
  Python lists (made once per scene, outside the timing);
* ``refexp checked``: the default method (the checked speaker), held to 2x the learned one;
* ``refexp Scene``: a scene prepared once (``refexp.Scene``), then ``scene.describe(t)``;
  ``in turn``: every target of one scene before the next (the thread's memory then keeps the
  scene's RPN rows from call to call; the other rows take another scene at every call).

All peers are single-threaded (torch gets ``set_num_threads(1)``). Scenes have a realistic class
mix: about N/3 classes, so most objects share their class with others. The numbers are medians
over many calls, cycling over targets and 16 scenes per size; the peers take turns in five
rounds, so that a load which comes and goes falls on all of them alike.
``describe_batch`` is measured with the checked and the learned method.

    python benches/peers.py            # N = 5 ... 200, a few minutes
    python benches/peers.py --quick    # under a minute
    python benches/peers.py --json out.json
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import refexp

CLASSES = ["cup", "book", "bottle", "apple", "fork", "knife", "plate", "bowl", "mouse"]


def scene(n: int, seed: int) -> tuple[np.ndarray, list[str]]:
    """n boxes (xyxy, normalised) and labels from about n/3 classes."""
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 0.9
    wh = 0.02 + rng.random((n, 2)) * (0.98 - xy) * 0.5
    boxes = np.hstack([xy, xy + wh]).astype(np.float32)
    k = min(max(n // 3, 1), len(CLASSES))
    return boxes, [CLASSES[(i * 7 + i // 3) % k] for i in range(n)]


# ---- the algorithm on batch functions (shared by the numpy and torch peers) ----------------


def select(
    xywh: np.ndarray,
    labels: list[str],
    t: int,
    rpn: Callable[[np.ndarray], np.ndarray],
    rin: Callable[[np.ndarray], np.ndarray],
    threshold: float = 0.5,
) -> str:
    """Eq. 1-4 and ambiguity elimination for target t; returns the words."""
    n = len(labels)
    subjects = [t] + [u for u in range(n) if u != t and labels[u] == labels[t]]
    ii = np.repeat(subjects, n - 1)
    jj = np.concatenate([[j for j in range(n) if j != i] for i in subjects]).astype(int)
    x = np.concatenate([xywh[ii], xywh[jj]], axis=1)
    p = rpn(x)
    rows, rels = np.nonzero(p > threshold)
    c = rin(np.concatenate([x[rows], np.eye(6, dtype=np.float32)[rels]], axis=1))
    kept: dict[tuple[int, int], tuple[float, int]] = {}
    target: list[tuple[float, int, int, float]] = []
    for row, r, cv in zip(rows.tolist(), rels.tolist(), c.tolist()):
        i, j = int(ii[row]), int(jj[row])
        if i == t:
            target.append((cv, j, r, float(p[row, r])))
        elif (i, r) not in kept or cv > kept[(i, r)][0]:
            kept[(i, r)] = (cv, j)
    blocked = {(r, labels[j]) for (i, r), (cv, j) in kept.items() if j != t}
    best = None
    for cand in target:
        if (cand[2], labels[cand[1]]) not in blocked and (best is None or cand[0] > best[0]):
            best = cand
    if best is None:
        for cand in target:
            if best is None or cand[0] > best[0]:
                best = cand
    if best is None:
        return f"the {labels[t]}"
    return f"the {labels[t]} {refexp.PHRASES[best[2]]} the {labels[best[1]]}"


def xywh_of(boxes: np.ndarray) -> np.ndarray:
    out = boxes.copy()
    out[:, 2:] -= out[:, :2]
    return out


def numpy_net(layers: list[tuple[np.ndarray, np.ndarray, str]]) -> Callable[[np.ndarray], Any]:
    def run(x: np.ndarray) -> np.ndarray:
        for w, b, act in layers:
            x = x @ w.T + b
            if act == "relu":
                x = np.maximum(x, 0.0)
            elif act == "sigmoid":
                x = 1.0 / (1.0 + np.exp(-x))
            elif act == "softmax":
                e = np.exp(x - x.max(axis=1, keepdims=True))
                x = e / e.sum(axis=1, keepdims=True)
        return x

    return run


def torch_net(layers: list[tuple[np.ndarray, np.ndarray, str]]) -> Any:
    import torch

    mods: list[Any] = []
    for w, b, act in layers:
        lin = torch.nn.Linear(w.shape[1], w.shape[0])
        with torch.no_grad():
            lin.weight.copy_(torch.from_numpy(w))
            lin.bias.copy_(torch.from_numpy(b))
        mods.append(lin)
        if act == "relu":
            mods.append(torch.nn.ReLU())
        elif act == "sigmoid":
            mods.append(torch.nn.Sigmoid())
        elif act == "softmax":
            mods.append(torch.nn.Softmax(dim=1))
    return torch.nn.Sequential(*mods).eval()


def torch_peers(model: refexp.Model) -> dict[str, Callable[..., str]]:
    import torch

    torch.set_num_threads(1)
    rpn_t, rin_t = torch_net(model.layers("rpn")), torch_net(model.layers("rin"))

    def batched(x: np.ndarray, net: Any) -> np.ndarray:
        with torch.inference_mode():
            return net(torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32))).numpy()

    def naive(x: np.ndarray, net: Any) -> np.ndarray:
        with torch.inference_mode():
            rows = [net(torch.tensor(row[None], dtype=torch.float32)).numpy() for row in x]
        return np.concatenate(rows) if rows else np.zeros((0, 6), np.float32)

    def peer(run: Callable[[np.ndarray, Any], np.ndarray]) -> Callable[..., str]:
        return lambda b, lab, t: select(
            xywh_of(b), lab, t, lambda x: run(x, rpn_t), lambda x: run(x, rin_t).reshape(-1)
        )

    return {"torch naive": peer(naive), "torch batched": peer(batched)}


def timed(fn: Callable[[int], Any], first: int, calls: int, budget_s: float) -> list[int]:
    """Wall times (ns) of fn(k) for k = first, first + 1, ... (stops early after budget_s)."""
    times = []
    start = time.perf_counter()
    for k in range(first, first + calls):
        t0 = time.perf_counter_ns()
        fn(k)
        times.append(time.perf_counter_ns() - t0)
        if time.perf_counter() - start > budget_s and len(times) >= 5:
            break
    return times


#: Rounds the peers take turns in: a load that comes and goes on a shared machine falls on
#: every peer alike, so their ratios hold.
ROUNDS = 5


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer sizes and calls (< 1 minute)")
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--no-torch", action="store_true", help="skip the torch peers")
    ap.add_argument("--json", default=None, help="also write the figures here")
    args = ap.parse_args(argv)
    sizes = args.sizes or ([5, 20, 100] if args.quick else [5, 10, 20, 50, 100, 200])
    calls, budget = (400, 1.5) if args.quick else (3000, 6.0)
    refexp.set_parallel(False)
    model = refexp.Model.default()
    peers: dict[str, Callable[..., Any]] = {}
    if not args.no_torch:
        try:
            peers.update(torch_peers(model))
        except ImportError:
            print("torch is not installed: torch peers skipped", file=sys.stderr)
    rpn_np, rin_np = numpy_net(model.layers("rpn")), numpy_net(model.layers("rin"))
    peers["numpy batched"] = lambda b, lab, t: select(
        xywh_of(b), lab, t, rpn_np, lambda x: rin_np(x).reshape(-1)
    )
    learned = {"model": model, "method": "learned"}
    peers["refexp (numpy)"] = lambda b, lab, t: refexp.describe(b, lab, t, **learned)
    # The boxes as Python lists of floats, made once per scene (not timed): the input of a
    # caller whose boxes are lists already.
    as_lists: dict[int, Any] = {}

    def from_lists(b: np.ndarray, lab: list[str], t: int) -> Any:
        key = id(b)
        if key not in as_lists:
            as_lists[key] = (b, b.tolist())  # keeps b alive: ids stay unique
        return refexp.describe(as_lists[key][1], lab, t, **learned)

    peers["refexp (lists)"] = from_lists
    # The default method, which checks its words with both listeners (its budget: 2x learned).
    peers["refexp checked"] = lambda b, lab, t: refexp.describe(b, lab, t, model=model)
    # A scene prepared once (refexp.Scene), then described target after target.
    prepared: dict[int, Any] = {}

    def on_scene(b: np.ndarray, lab: list[str], t: int, method: str) -> Any:
        key = id(b)
        if key not in prepared:
            prepared[key] = (b, refexp.Scene(b, lab))  # keeps b alive: ids stay unique
        return prepared[key][1].describe(t, method=method, model=model)

    peers["refexp Scene, learned"] = lambda b, lab, t: on_scene(b, lab, t, "learned")
    peers["refexp Scene, checked"] = lambda b, lab, t: on_scene(b, lab, t, "checked")
    # The same, every target of a scene in turn before the next scene (the other rows take a
    # new scene each call, so that no call finds work of the call before).
    peers["refexp Scene in turn, learned"] = lambda b, lab, t: on_scene(b, lab, t, "learned")
    peers["refexp Scene in turn, checked"] = lambda b, lab, t: on_scene(b, lab, t, "checked")

    results: dict[str, dict[int, float]] = {name: {} for name in peers}
    agree: dict[int, str] = {}
    for n in sizes:
        scenes = [scene(n, 1000 * n + s) for s in range(16)]
        # The numpy peer and refexp must say the same words (same weights, same algorithm).
        same = sum(
            select(xywh_of(b), lab, t, rpn_np, lambda x: rin_np(x).reshape(-1))
            == refexp.describe(b, lab, t, **learned).text
            for b, lab in scenes
            for t in range(min(n, 10))
        )
        agree[n] = f"{same}/{len(scenes) * min(n, 10)}"
        samples: dict[str, list[int]] = {name: [] for name in peers}
        for r in range(ROUNDS):
            for name, fn in peers.items():
                few = name == "torch naive"
                each = (calls // 20 if few else calls) // ROUNDS
                if "in turn" in name:
                    call = lambda k, fn=fn, sc=scenes, n=n: fn(*sc[(k // n) % len(sc)], k % n)  # noqa: E731
                else:
                    call = lambda k, fn=fn, sc=scenes, n=n: fn(*sc[k % len(sc)], (k * 7) % n)  # noqa: E731
                if r == 0:
                    for k in range(min(3, each)):
                        call(k)
                samples[name] += timed(
                    call, r * each, max(each, 1), (budget / 3 if few else budget) / ROUNDS
                )
        for name in peers:
            results[name][n] = statistics.median(samples[name]) / 1e3
            print(f"  N={n:<4} {name:<15} {results[name][n]:>11.2f} us", file=sys.stderr)

    cpu = cpu_name()
    print("\nOne describe() call, median microseconds (ratio = peer / refexp with numpy input)")
    print(f"CPU: {cpu}; refexp SIMD path: {refexp.simd_path()}; one thread\n")
    header = "| approach | " + " | ".join(f"N={n}" for n in sizes) + " |"
    print(header)
    print("|---" * (len(sizes) + 1) + "|")
    base = results["refexp (numpy)"]
    for name, row in results.items():
        cells = []
        for n in sizes:
            v = row[n]
            r = v / base[n]
            ratio = f"{r:.1f}x" if r < 10 else f"{r:.0f}x"
            cells.append(f"{fmt(v)} ({ratio})" if name != "refexp (numpy)" else fmt(v))
        print(f"| {name} | " + " | ".join(cells) + " |")
    print(f"\nnumpy peer and refexp said the same words: {agree}")
    batch = {
        method: batch_throughput(model, 20, 400 if args.quick else 2000, method)
        for method in ("checked", "learned")
    }
    for method, b in batch.items():
        print(
            f"\ndescribe_batch ({method}), N=20 scenes: {b['1']:,.0f} scenes/s on 1 thread, "
            f"{b['pool']:,.0f} scenes/s on the pool ({refexp.num_threads()} threads)"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "cpu": cpu,
                    "simd": refexp.simd_path(),
                    "median_us": results,
                    "agreement": agree,
                    "batch_scenes_per_s": batch,
                },
                f,
                indent=2,
            )
    return 0


def batch_throughput(model: refexp.Model, n: int, count: int, method: str) -> dict[str, float]:
    """Scenes per second of describe_batch, best of 5, sequential and on the pool."""
    items = [(*scene(n, 7 + k), k % n) for k in range(count)]
    out = {}
    for key, parallel in (("1", False), ("pool", True)):
        refexp.set_parallel(parallel)
        best = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            refexp.describe_batch(items, model=model, method=method)
            best = min(best, time.perf_counter() - t0)
        out[key] = count / best
    refexp.set_parallel(False)
    return out


def fmt(us: float) -> str:
    return f"{us / 1000:.2f} ms" if us >= 1000 else f"{us:.1f} µs"


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


if __name__ == "__main__":
    raise SystemExit(main())
