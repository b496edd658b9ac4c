"""The benchmark's methods: every one takes its relations from one speaker model (the
learned method and the checked speaker through `refexp.describe_all`, KRREG, the nearest
object, a random candidate)."""

from __future__ import annotations

import random
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..._refexp import PHRASES, RELATIONS
from ...errors import InputError, LearnedMethodWarning
from ...model import Model
from .scenes import METHODS, BenchScene, Said

__all__ = ["Method", "described", "krreg", "methods_for", "nearest", "random_relation"]


def _from_expression(e: Any) -> Said | None:
    if not e.found:
        return None
    return Said(
        e.target,
        e.target_label,
        tuple(e.relations),
        e.reference,
        e.reference_label,
        e.text,
        True,
        e.form,
        tuple(e.references),
        e.position,
        e.unique,
    )


def _said(scene: BenchScene, t: int, rel: int, ref: int) -> Said:
    lab = scene.labels[t].replace("_", " ")
    ref_lab = scene.labels[ref].replace("_", " ")
    return Said(t, lab, (RELATIONS[rel],), ref, ref_lab, f"the {lab} {PHRASES[rel]} the {ref_lab}")


Method = Callable[[BenchScene, Sequence[int]], dict[int, Said | None]]


def described(
    model: Model, threshold: float = 0.5, method: str = "learned", min_lead: float | None = None
) -> Method:
    """What ``describe_all(method=...)`` says: the paper's method, or the checked speaker
    (whose check requires a lead of ``min_lead``, default `refexp.DEFAULT_MIN_LEAD`)."""
    from ...describe import describe_all

    def run(scene: BenchScene, targets: Sequence[int]) -> dict[int, Said | None]:
        with warnings.catch_warnings():
            # The benchmark measures the learned method on the bundled model on purpose.
            warnings.simplefilter("ignore", LearnedMethodWarning)
            all_ = describe_all(
                scene.boxes,
                scene.labels,
                box_format="xywh",
                model=model,
                threshold=threshold,
                method=method,
                min_lead=min_lead,
            )
        return {t: _from_expression(all_[t]) for t in targets}

    return run


def krreg(model: Model, threshold: float = 0.5) -> Method:
    from ...describe import describe

    def run(scene: BenchScene, targets: Sequence[int]) -> dict[int, Said | None]:
        return {
            t: _from_expression(
                describe(
                    scene.boxes,
                    scene.labels,
                    t,
                    box_format="xywh",
                    method="krreg",
                    model=model,
                    threshold=threshold,
                )
            )
            for t in targets
        }

    return run


def _centres(b: np.ndarray) -> np.ndarray:
    return b[:, :2] + b[:, 2:] / 2


def nearest(model: Model) -> Method:
    """The closest other object is the reference; the relation is RPN's most probable."""

    def run(scene: BenchScene, targets: Sequence[int]) -> dict[int, Said | None]:
        c = _centres(scene.boxes)
        out: dict[int, Said | None] = {}
        for t in targets:
            d = np.linalg.norm(c - c[t], axis=1)
            d[t] = np.inf
            ref = int(np.argmin(d))
            p = model.presence(scene.boxes[[t]], scene.boxes[[ref]], box_format="xywh")[0]
            out[t] = _said(scene, t, int(np.argmax(p)), ref)
        return out

    return run


def random_relation(model: Model, seed: int = 0, threshold: float = 0.5) -> Method:
    """A uniformly random candidate (relation with p > T, any reference), seeded per scene and
    target; the nearest baseline's answer when the target has no candidate."""
    near = nearest(model)

    def run(scene: BenchScene, targets: Sequence[int]) -> dict[int, Said | None]:
        out: dict[int, Said | None] = {}
        n = len(scene.labels)
        for t in targets:
            others = [j for j in range(n) if j != t]
            p = model.presence(
                scene.boxes[[t] * len(others)], scene.boxes[others], box_format="xywh"
            )
            cands = [(r, others[k]) for k, r in zip(*np.nonzero(p > threshold))]
            if not cands:
                out[t] = near(scene, [t])[t]
                continue
            rng = random.Random(f"{seed}:{scene.name}:{t}")
            r, ref = cands[rng.randrange(len(cands))]
            out[t] = _said(scene, t, int(r), int(ref))
        return out

    return run


def methods_for(
    model: Model,
    threshold: float = 0.5,
    names: Sequence[str] = METHODS,
    min_lead: float | None = None,
) -> dict[str, Method]:
    """The benchmark's methods, every one taking its relations from ``model``."""
    makers: dict[str, Callable[[], Method]] = {
        "checked": lambda: described(model, threshold, "checked", min_lead),
        "learned": lambda: described(model, threshold),
        "krreg": lambda: krreg(model, threshold),
        "nearest": lambda: nearest(model),
        "random": lambda: random_relation(model, threshold=threshold),
    }
    unknown = sorted(set(names) - set(makers))
    if unknown:
        raise InputError(f"unknown methods {unknown}; choose from {', '.join(METHODS)}")
    return {n: makers[n]() for n in names}
