"""describe() and KRREG against the plain-Python reference on seeded random scenes with
repeated classes, ties (duplicate boxes) and degenerate boxes (zero width or height)."""

from __future__ import annotations

import numpy as np
import pytest

import refexp

import reference

VOCAB = ["cup", "book", "sports_ball", "bottle"]


def random_scene(rng: np.random.Generator) -> tuple[np.ndarray, list[str]]:
    n = int(rng.integers(1, 11))
    x = rng.uniform(0, 0.9, n)
    y = rng.uniform(0, 0.9, n)
    w = rng.uniform(0, 1, n) * (1 - x)
    h = rng.uniform(0, 1, n) * (1 - y)
    boxes = np.stack([x, y, w, h], 1).astype(np.float32)
    for i in range(n):
        u = rng.random()
        if u < 0.1:
            boxes[i, 2] = 0.0  # degenerate: no width
        elif u < 0.15:
            boxes[i, 3] = 0.0
        elif u < 0.3 and i > 0:
            boxes[i] = boxes[int(rng.integers(0, i))]  # duplicate box: exact ties
    k = int(rng.integers(1, 4))
    labels = [VOCAB[int(v)] for v in rng.integers(0, k, n)]
    return boxes, labels


def compare(model: refexp.Model, seed: int, scenes: int, threshold: float) -> int:
    rng = np.random.default_rng(seed)
    targets = 0
    for _ in range(scenes):
        boxes, labels = random_scene(rng)
        net = reference.Networks(model, boxes)
        learned_all = refexp.describe_all(
            boxes, labels, box_format="xywh", model=model, threshold=threshold
        )
        for t in range(len(boxes)):
            for method, ref in (
                ("learned", reference.learned(net, labels, t, threshold)),
                ("krreg", reference.krreg(net, boxes, labels, t, threshold)),
            ):
                got = refexp.describe(
                    boxes,
                    labels,
                    t,
                    box_format="xywh",
                    model=model,
                    method=method,
                    threshold=threshold,
                )
                mine = {k: getattr(got, k) for k in ref}
                assert mine == ref, (method, boxes.tolist(), labels, t)
                assert got.method == method and got.target == t
            assert learned_all[t] == refexp.describe(
                boxes, labels, t, box_format="xywh", model=model, threshold=threshold
            )
            targets += 1
    return targets


def test_matches_reference_with_random_weights(toy_model: refexp.Model) -> None:
    assert compare(toy_model, seed=1, scenes=1000, threshold=0.5) > 3000


def test_matches_reference_with_a_low_threshold(toy_model: refexp.Model) -> None:
    # T = 0.3 lets two relations hold between one pair: KRREG then tries sets of relations.
    compare(toy_model, seed=2, scenes=300, threshold=0.3)


def test_matches_reference_with_the_authors_networks(dogan_model: refexp.Model) -> None:
    assert compare(dogan_model, seed=3, scenes=1000, threshold=0.5) > 3000


def test_reference_sees_ambiguity_and_silence(dogan_model: refexp.Model) -> None:
    """The comparison is not vacuous: the random scenes reach every branch."""
    rng = np.random.default_rng(3)
    seen = {"fallback": 0, "silent": 0, "multi": 0, "unique": 0}
    for _ in range(300):
        boxes, labels = random_scene(rng)
        for t in range(len(boxes)):
            e = refexp.describe(boxes, labels, t, box_format="xywh", model=dogan_model)
            k = refexp.describe(
                boxes, labels, t, box_format="xywh", model=dogan_model, method="krreg"
            )
            seen["fallback"] += e.found and e.relation is not None and not e.unique
            seen["unique"] += e.unique and e.relation is not None
            seen["silent"] += not k.found
    rng = np.random.default_rng(2)
    for _ in range(300):
        boxes, labels = random_scene(rng)
        for t in range(len(boxes)):
            k = refexp.describe(
                boxes,
                labels,
                t,
                box_format="xywh",
                model=dogan_model,
                method="krreg",
                threshold=0.2,
            )
            seen["multi"] += len(k.relations) > 1
    assert all(v > 0 for v in seen.values()), seen


@pytest.mark.parametrize("seed", [11, 12])
def test_same_input_same_output(toy_model: refexp.Model, seed: int) -> None:
    rng = np.random.default_rng(seed)
    boxes, labels = random_scene(rng)
    runs = [
        refexp.describe_all(boxes, labels, box_format="xywh", model=toy_model) for _ in range(5)
    ]
    assert all(r == runs[0] for r in runs)


@pytest.mark.parametrize("method", ["checked", "learned", "krreg"])
def test_work_kept_between_calls_never_changes_an_answer(
    method: str, toy_model: refexp.Model
) -> None:
    # A thread keeps a scene's RPN rows (and per-object parts) from call to call while the
    # boxes stay the same: a target described after others of its scene, after the same
    # boxes with other labels, or after another model, says what it says alone.
    model, other = refexp.Model.default(), toy_model
    rng = np.random.default_rng(5)
    for _ in range(12):
        n = int(rng.integers(2, 30))
        xy = rng.uniform(0, 0.8, (n, 2))
        boxes = np.concatenate([xy, xy + rng.uniform(0.02, 0.2, (n, 2))], 1).astype(np.float32)
        labels = [["cup", "book", "plate", "bowl"][int(k)] for k in rng.integers(0, 4, n)]
        relabelled = [labels[(i + 1) % n] for i in range(n)]
        fresh = []
        for t in range(n):
            # Another scene in between: every call finds nothing of this one kept.
            refexp.describe(boxes[::-1].copy(), labels[::-1], 0, model=other, method=method)
            fresh.append(refexp.describe(boxes, labels, t, model=model, method=method))
        scene = refexp.Scene(boxes, labels)
        in_turn = [scene.describe(t, model=model, method=method) for t in range(n)]
        assert in_turn == fresh
        refexp.describe(boxes, relabelled, 0, model=model, method=method)
        assert [
            refexp.describe(boxes, labels, t, model=model, method=method) for t in range(n)
        ] == fresh
        assert scene.describe_all(model=model, method=method) == fresh
