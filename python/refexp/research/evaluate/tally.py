"""Judging and counting: a `Table` (one speaker, its outside judge, its methods), the
outcome of one expression under both listeners, the per-method tallies and the bootstrap."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..._refexp import RELATIONS, label_key
from ...errors import InputError
from ...listen import decide, resolve, resolve_strict
from ...model import Model
from ...phrase import Phrase, parse
from .methods import Method
from .scenes import FORMS, MARGINS, OUTCOMES, SIGMAS, BenchScene, Said

__all__ = ["MethodTally", "Table", "bootstrap_interval", "judge_one", "model_info"]


@dataclass(frozen=True)
class Table:
    """One speaker model, the judge of its expressions, and the methods built on the speaker.

    Raises:
        InputError: the judge's weights equal the speaker's (by content hash), unless
            ``allow_self_judge``; the table is then marked ``self_judged``.
    """

    name: str
    speaker: Model
    judge: Model
    methods: dict[str, Method]
    allow_self_judge: bool = False

    def __post_init__(self) -> None:
        if self.self_judged and not self.allow_self_judge:
            raise InputError(
                f"table {self.name!r}: the judge ({self.judge.provenance}) has the same weights "
                f"as the speaker ({self.speaker.provenance}), so it would judge its own words; "
                "pass a different judge model (or allow_self_judge / --allow-self-judge to "
                "label the table self-judged)"
            )

    @property
    def self_judged(self) -> bool:
        return self.speaker.content_hash == self.judge.content_hash


def model_info(m: Model) -> dict[str, str]:
    return {"hash": m.content_hash, "provenance": m.provenance}


def _outcome(res: Any, t: int) -> str:
    if res.unclear or res.referent is None:
        return "unclear"
    return "correct" if res.referent == t else "wrong"


def bootstrap_interval(
    hits: np.ndarray, totals: np.ndarray, resamples: int = 1000, seed: int = 0
) -> tuple[float, float]:
    """95 % percentile bootstrap interval, in percent, of ``sum(hits) / sum(totals)`` when the
    scenes (the entries) are resampled with replacement; seeded, so it is reproducible."""
    if len(totals) == 0 or totals.sum() == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(totals), size=(resamples, len(totals)))
    ratios = hits[idx].sum(axis=1) / np.maximum(totals[idx].sum(axis=1), 1)
    lo, hi = np.percentile(ratios, [2.5, 97.5])
    return (100.0 * float(lo), 100.0 * float(hi))


@dataclass
class MethodTally:
    """Everything counted for one method of one table."""

    soft: Counter[str] = field(default_factory=Counter)
    strict: Counter[str] = field(default_factory=Counter)
    grid: Counter[tuple[float, float]] = field(default_factory=Counter)
    natural: Counter[str] = field(default_factory=Counter)
    said: Counter[str] = field(default_factory=Counter)
    said_match: Counter[str] = field(default_factory=Counter)
    mirror: Counter[str] = field(default_factory=Counter)
    forms: Counter[str] = field(default_factory=Counter)
    # Soft outcomes of the expressions the method marked unique, and of the others.
    unique: Counter[str] = field(default_factory=Counter)
    not_unique: Counter[str] = field(default_factory=Counter)
    # How it talks: expressions said, words, same-class and ambiguous references.
    speech: Counter[str] = field(default_factory=Counter)
    # Per scene: targets, soft-correct, strict-correct (for the bootstrap).
    per_scene: list[tuple[int, int, int]] = field(default_factory=list)

    def report(self, resamples: int, seed: int) -> dict[str, Any]:
        total = sum(self.strict.values()) or 1
        scenes = np.asarray(self.per_scene, dtype=np.int64).reshape(-1, 3)
        nat = self.natural
        n_said = sum(self.said.values()) or 1
        pct = {
            "soft": {o: 100.0 * self.soft[o] / total for o in OUTCOMES},
            "strict": {o: 100.0 * self.strict[o] / total for o in OUTCOMES},
        }
        return {
            **pct,
            "soft_correct_ci95": bootstrap_interval(scenes[:, 1], scenes[:, 0], resamples, seed),
            "strict_correct_ci95": bootstrap_interval(scenes[:, 2], scenes[:, 0], resamples, seed),
            "soft_correct_by_sigma_margin": {
                f"sigma={s},margin={m}": 100.0 * self.grid[(s, m)] / total
                for s in SIGMAS
                for m in MARGINS
            },
            "naturalness": {
                "targets_with_annotations": nat["annotated"],
                "exact_match": 100.0 * nat["exact"] / (nat["annotated"] or 1),
                "class_match": 100.0 * nat["class"] / (nat["annotated"] or 1),
            },
            "relations_said": {r: 100.0 * self.said[r] / n_said for r in RELATIONS},
            "relation_sets": 100.0 * self.said["#sets"] / (total - self.soft["none"] or 1),
            "exact_match_by_relation": {
                r: (100.0 * self.said_match[r] / self.said[r]) if self.said[r] else None
                for r in RELATIONS
            },
            "mirror_changed": 100.0 * self.mirror["changed"] / (sum(self.mirror.values()) or 1),
            "forms": {f: 100.0 * self.forms[f] / total for f in FORMS},
            "unique": {
                "share": 100.0 * sum(self.unique.values()) / total,
                "soft_correct": 100.0 * self.unique["correct"] / (sum(self.unique.values()) or 1),
            },
            "not_unique": {
                "share": 100.0 * sum(self.not_unique.values()) / total,
                "soft_wrong": 100.0
                * self.not_unique["wrong"]
                / (sum(self.not_unique.values()) or 1),
                "soft_correct": 100.0
                * self.not_unique["correct"]
                / (sum(self.not_unique.values()) or 1),
            },
            "speech": {
                "said": self.speech["said"],
                "words_per_expression": self.speech["words"] / (self.speech["said"] or 1),
                "same_class_references": 100.0
                * self.speech["same_class"]
                / (self.speech["said"] or 1),
                "ambiguous_references": self.speech["ambiguous"],
            },
        }


def _references(p: Phrase) -> list[Phrase]:
    """Every reference phrase of a phrase, nested ones included."""
    out: list[Phrase] = []
    for q in p.qualifiers:
        for r in q.references:
            out += [r, *_references(r)]
    return out


def count_speech(tally: MethodTally, scene: BenchScene, said: Said) -> None:
    """Counts how an expression talks: its words, whether a reference is of the target's own
    class, and whether a reference is ambiguous: said with no qualifier of its own while its
    class has several objects besides the target."""
    keys = [label_key(v) for v in scene.labels]
    phrase = parse(said.text, scene.labels).phrase
    refs = _references(phrase)
    tally.speech["said"] += 1
    tally.speech["words"] += len(said.text.split())
    tally.speech["same_class"] += any(r.label == keys[said.target] for r in refs)

    def others(label: str | None) -> int:
        return keys.count(label or "") - (label == keys[said.target])

    tally.speech["ambiguous"] += any(others(r.label) > 1 and not r.qualifiers for r in refs)


def judge_one(
    tally: MethodTally,
    scene: BenchScene,
    t: int,
    said: Said | None,
    flipped: Said | None,
    annotated: set[tuple[int, int]],
    judge: Model,
    sigma: float,
    margin: float,
) -> dict[str, Any]:
    """Judges one expression with both listeners and counts it; returns its dump row."""
    row: dict[str, Any] = {"text": said.text if said else ""}
    if said is None:
        tally.soft["none"] += 1
        tally.strict["none"] += 1
        tally.mirror["same" if flipped is None else "changed"] += 1
        row["soft"] = row["strict"] = "none"
        return row
    st = _outcome(resolve_strict(said, scene.boxes, scene.labels, box_format="xywh"), t)
    tally.strict[st] += 1
    row["strict"] = st
    for s in SIGMAS if sigma in SIGMAS else (*SIGMAS, sigma):
        res = resolve(
            said, scene.boxes, scene.labels, box_format="xywh", model=judge, sigma=s, min_lead=0.0
        )
        for m in MARGINS:
            tally.grid[(s, m)] += _outcome(decide(res.scores, m), t) == "correct"
        if s == sigma:
            row["soft"] = _outcome(decide(res.scores, margin), t)
            tally.soft[row["soft"]] += 1
    # Naturalness against the people's annotations of this target.
    rels = {RELATIONS.index(r) for r in said.relations}
    if annotated:
        tally.natural["annotated"] += 1
        exact = any((said.reference, r) in annotated for r in rels)
        ref_lab = scene.labels[said.reference] if said.reference is not None else None
        tally.natural["exact"] += exact
        tally.natural["class"] += any(
            scene.labels[o] == ref_lab and r in rels for o, r in annotated
        )
        for r in said.relations:
            tally.said_match[r] += exact
    for r in said.relations:
        tally.said[r] += 1
    tally.said["#sets"] += len(said.relations) > 1
    tally.forms[said.form] += 1
    if said.unique:
        tally.unique[row["soft"]] += 1
    else:
        tally.not_unique[row["soft"]] += 1
    count_speech(tally, scene, said)
    ok = flipped is not None and flipped.parts() == said.parts(mirrored=True)
    tally.mirror["same" if ok else "changed"] += 1
    return row
