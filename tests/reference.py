"""Slow, plain-Python reference implementations of the learned method and KRREG, written
from the wording of the paper and the data share's notes (not from the Rust code). The network
outputs come from ``Model.presence`` / ``Model.informativeness``, whose parity with the authors'
Keras networks is tested separately, so a comparison here tests the selection logic alone.
"""

from __future__ import annotations

from collections import Counter
from itertools import combinations
from typing import Any

import numpy as np

RELATIONS = ("right_of", "left_of", "on_top_of", "at_bottom_of", "in_front_of", "behind")
PHRASES = {
    "right_of": "to the right of",
    "left_of": "to the left of",
    "on_top_of": "on top of",
    "at_bottom_of": "at the bottom of",
    "in_front_of": "in front of",
    "behind": "behind",
}
KRREG_PRIORITY = ("behind", "in_front_of", "left_of", "right_of", "on_top_of", "at_bottom_of")


def words(label: str) -> str:
    return " ".join(label.replace("_", " ").split())


class Networks:
    """All-pairs network outputs for one scene (boxes normalised xywh)."""

    def __init__(self, model: Any, boxes: np.ndarray) -> None:
        n = len(boxes)
        self.n = n
        pairs = [(i, j) for i in range(n) for j in range(n) if i != j]
        self.p: dict[tuple[int, int], np.ndarray] = {}
        self.c: dict[tuple[int, int, int], float] = {}
        if not pairs:
            return
        ti = np.array([boxes[i] for i, _ in pairs], dtype=np.float32)
        rj = np.array([boxes[j] for _, j in pairs], dtype=np.float32)
        p = model.presence(ti, rj, box_format="xywh")
        for k, ij in enumerate(pairs):
            self.p[ij] = p[k]
        tri = [(i, j, r) for (i, j) in pairs for r in range(6)]
        c = model.informativeness(
            np.array([boxes[i] for i, _, _ in tri], dtype=np.float32),
            np.array([boxes[j] for _, j, _ in tri], dtype=np.float32),
            [r for _, _, r in tri],
            box_format="xywh",
        )
        for k, ijr in enumerate(tri):
            self.c[ijr] = float(c[k])


def result(
    text: str,
    relations: tuple[str, ...] = (),
    reference: int | None = None,
    presence: float | None = None,
    informativeness: float | None = None,
    unique: bool = True,
    found: bool = True,
) -> dict[str, Any]:
    return dict(
        text=text,
        relations=relations,
        reference=reference,
        presence=presence,
        informativeness=informativeness,
        unique=unique,
        found=found,
    )


def learned(net: Networks, labels: list[str], t: int, T: float = 0.5) -> dict[str, Any]:
    n = net.n
    cls = [words(x) for x in labels]
    if n == 1:
        return result(f"the {cls[t]}")
    # Eq. 1: S_i, the relations of i with presence above T
    S = {
        i: [(r, j) for j in range(n) if j != i for r in range(6) if net.p[(i, j)][r] > T]
        for i in range(n)
    }
    # Eq. 2: per object and relation category, the most informative reference
    kept: list[tuple[int, int, int]] = []
    for i in range(n):
        for r in range(6):
            best = None
            for rr, j in S[i]:
                if rr == r and (best is None or net.c[(i, j, r)] > net.c[(i, best, r)]):
                    best = j
            if best is not None:
                kept.append((i, r, best))
    # Eq. 3: the kept relations that do not involve the target
    distractors = [(u, r, v) for (u, r, v) in kept if u != t and v != t]

    def ambiguous(r: int, j: int) -> bool:
        return any(rr == r and cls[u] == cls[t] and cls[v] == cls[j] for (u, rr, v) in distractors)

    def best_of(cands: list[tuple[int, int]]) -> tuple[int, int] | None:
        best = None
        for r, j in cands:
            if best is None or net.c[(t, j, r)] > net.c[(t, best[1], best[0])]:
                best = (r, j)
        return best

    survivors = [(r, j) for (r, j) in S[t] if not ambiguous(r, j)]
    pick, unique = best_of(survivors), True
    if pick is None:
        pick, unique = best_of(S[t]), False
    if pick is None:
        alone = all(cls[u] != cls[t] for u in range(n) if u != t)
        return result(f"the {cls[t]}", unique=alone)
    r, j = pick
    key = RELATIONS[r]
    return result(
        f"the {cls[t]} {PHRASES[key]} the {cls[j]}",
        (key,),
        j,
        float(net.p[(t, j)][r]),
        net.c[(t, j, r)],
        unique,
    )


def krreg(
    net: Networks, boxes: np.ndarray, labels: list[str], t: int, T: float = 0.5
) -> dict[str, Any]:
    n = net.n
    cls = [words(x) for x in labels]
    if n == 1:
        return result(f"the {cls[t]}")
    b = np.asarray(boxes, dtype=np.float32)
    half = np.float32(0.5)
    D = [u for u in range(n) if u != t and cls[u] == cls[t]]
    L = [v for v in range(n) if cls[v] != cls[t]]
    count = Counter(cls)
    ct = (b[t, 0] + half * b[t, 2], b[t, 1] + half * b[t, 3])

    def rank(v: int) -> np.float32:
        dx = (b[v, 0] + half * b[v, 2]) - ct[0]
        dy = (b[v, 1] + half * b[v, 3]) - ct[1]
        d = max(np.sqrt(np.float32(dx * dx + dy * dy)), np.float32(1e-6))
        return np.float32(b[v, 2] * b[v, 3]) / np.float32(d * np.float32(count[cls[v]]))

    order = sorted(L, key=lambda v: (-float(rank(v)), v))
    for v in order:
        held = [k for k in KRREG_PRIORITY if net.p[(t, v)][RELATIONS.index(k)] > T]
        subsets = [s for size in range(1, len(held) + 1) for s in combinations(held, size)]
        for s in subsets:
            shared = any(
                all(net.p[(d, j)][RELATIONS.index(k)] > T for k in s)
                for d in D
                for j in range(n)
                if cls[j] == cls[v]
            )
            if not shared:
                p = min(float(net.p[(t, v)][RELATIONS.index(k)]) for k in s)
                phrase = " and ".join(PHRASES[k] for k in s)
                return result(f"the {cls[t]} {phrase} the {cls[v]}", tuple(s), v, p, None)
    if not D:
        return result(f"the {cls[t]}")
    return result("", unique=False, found=False)
