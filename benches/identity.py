"""Whether a change to the engine changed its answers: every method's words on seeded scenes,
and the networks' numbers, written once and compared later.

A speed change must not change what refexp says. This writes, for ``--scenes`` seeded scenes
per method (3 to 24 objects, image and table views, with and without depth, both frames,
personal sides), every object's words with ``unique``, ``form``, ``presence`` and
``informativeness``, both from ``describe_all`` and from ``describe`` of each target (two
paths through the engine), and RPN and RIN on 20,000 seeded box pairs; ``--against``
compares a run with a file written before: words byte for byte, the numbers to ``--tol``
(1e-6).

    python benches/identity.py --write before.json            # on the engine before a change
    python benches/identity.py --against before.json          # after it: exits 1 on any change

The scenes come from Python's ``random.Random`` (the same on every platform and version).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
from typing import Any

import numpy as np

import refexp

CLASSES = ["cup", "book", "bottle", "apple", "fork", "knife", "plate", "bowl", "mouse"]
METHODS = ("checked", "learned", "krreg")


def scene(seed: int) -> tuple[list[list[float]], list[str], list[float] | None, dict[str, Any]]:
    """A seeded scene: normalised xyxy boxes, labels from a few classes, depth for a third of
    them, and the settings it is described with."""
    rng = random.Random(seed)
    n = rng.randint(3, 24)
    k = rng.randint(1, min(len(CLASSES), max(1, n // 2)))
    boxes = []
    for _ in range(n):
        x, y = rng.random() * 0.9, rng.random() * 0.9
        w, h = 0.02 + rng.random() * (0.98 - x) * 0.5, 0.02 + rng.random() * (0.98 - y) * 0.5
        boxes.append([x, y, x + w, y + h])
    labels = [CLASSES[rng.randrange(k)] for _ in range(n)]
    depth = [0.5 + 3 * rng.random() for _ in range(n)] if rng.random() < 1 / 3 else None
    settings = {
        "view": rng.choice(["image", "table"]),
        "frame": rng.choice(["camera", "facing"]),
        "personal": rng.random() < 0.2,
    }
    return boxes, labels, depth, settings


def number(x: float | None) -> float | None:
    return None if x is None or math.isnan(x) else float(x)


#: The two ways a scene is described: every object at once (which shares the all-pairs work)
#: and one target per call (the robot's call, which computes only what its answer needs).
KINDS = ("describe_all", "describe")


def words(scenes: int) -> dict[str, list[list[Any]]]:
    out: dict[str, list[list[Any]]] = {f"{m}, {k}": [] for m in METHODS for k in KINDS}
    for seed in range(scenes):
        boxes, labels, depth, settings = scene(seed)
        s = refexp.Scene(boxes, labels, depth=depth)
        for m in METHODS:
            said = {
                "describe_all": s.describe_all(method=m, **settings),
                "describe": [s.describe(t, method=m, **settings) for t in range(len(s))],
            }
            for k in KINDS:
                out[f"{m}, {k}"].extend(
                    [
                        seed,
                        e.target,
                        e.text,
                        e.unique,
                        e.form,
                        number(e.presence),
                        number(e.informativeness),
                    ]
                    for e in said[k]
                )
    return out


def networks(pairs: int) -> dict[str, list[Any]]:
    rng = np.random.default_rng(7)
    xy = rng.random((2 * pairs, 2)) * 0.9
    wh = 0.02 + rng.random((2 * pairs, 2)) * (0.98 - xy) * 0.5
    b = np.hstack([xy, xy + wh])
    t, r = b[:pairs], b[pairs:]
    m = refexp.Model.default()
    rels = [k % 6 for k in range(pairs)]
    return {
        "presence": m.presence(t, r).tolist(),
        "informativeness": m.informativeness(t, r, rels).tolist(),
    }


def compare(old: dict[str, Any], new: dict[str, Any], tol: float) -> int:
    bad = 0
    for m in new["words"]:
        if m not in old["words"]:
            print(f"{m}: not in the file written before (by an older version of this script)")
            bad += 1
            continue
        a, b = old["words"][m], new["words"][m]
        if len(a) != len(b):
            print(f"{m}: {len(a)} expressions before, {len(b)} now")
            bad += 1
            continue
        diff = 0
        for x, y in zip(a, b):
            same = x[:5] == y[:5] and all(
                (p is None and q is None) or (p is not None and q is not None and abs(p - q) <= tol)
                for p, q in zip(x[5:], y[5:])
            )
            if not same:
                if diff < 5:
                    print(f"{m}: {x} -> {y}")
                diff += 1
        print(f"{m}: {len(a) - diff} of {len(a)} expressions identical")
        bad += diff
    for key in ("presence", "informativeness"):
        a, b = np.asarray(old["networks"][key]), np.asarray(new["networks"][key])
        worst = float(np.max(np.abs(a - b)))
        print(f"{key}: {a.size} numbers, largest difference {worst:.2e}")
        bad += int(worst > tol)
    return bad


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=10_000)
    ap.add_argument("--pairs", type=int, default=20_000)
    ap.add_argument("--tol", type=float, default=1e-6)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="FILE")
    g.add_argument("--against", metavar="FILE")
    a = ap.parse_args()
    new = {"words": words(a.scenes), "networks": networks(a.pairs)}
    if a.write:
        with open(a.write, "w") as f:
            json.dump(new, f)
        print(f"wrote {sum(len(v) for v in new['words'].values())} expressions to {a.write}")
        return 0
    with open(a.against) as f:
        old = json.load(f)
    bad = compare(old, new, a.tol)
    print("identical" if bad == 0 else f"{bad} differences")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
