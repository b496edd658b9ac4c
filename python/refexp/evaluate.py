"""The paper's user study as a benchmark: on real annotated scenes, does each method's
expression let a listener find the object, and does it say what people said?

* **Scenes**: each image's annotated objects (VRD or Visual Genome format). Boxes of one label
  overlapping with IoU >= 0.9 are merged into one object. The targets are the objects that
  share their class with another object: the ambiguous cases the paper studies.
* **Tables by speaker model**: a `Table` holds one speaker model, one judge model and the
  methods, every one of which takes its relations from the speaker model: the learned method,
  KRREG, `nearest` (the closest object as the reference, RPN's most likely relation: the
  paper's Figure 2) and `random` (a random candidate relation with p > T, seeded).
* **An outside judge**: the soft listener (`refexp.resolve`) uses the table's judge model,
  whose weights must differ from the speaker's (`Model.content_hash`); a self-judged table is
  refused unless asked for, and then marked. The strict listener (the paper's rules) needs no
  model. Each expression is correct, unclear or wrong, or there is none (KRREG can be silent).
* **Intervals**: a seeded 95 % bootstrap over scenes on every "correct" figure.
* **Naturalness proxy**: how often the (relation, reference) said is one a person annotated
  for that target, exactly or up to the reference's class. Also the relations said, and how
  often an answer changes beyond left/right when the scene is mirrored.
"""

from __future__ import annotations

import json
import math
import random
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._convert import ious, to_xyxy
from ._refexp import DEFAULT_CHECK_MARGIN, MIRRORED, PHRASES, RELATIONS
from .errors import InputError, MissingExtraError
from .listen import DEFAULT_MARGIN, DEFAULT_SIGMA, decide, resolve, resolve_strict
from .model import Model

__all__ = [
    "METHODS",
    "OUTCOMES",
    "BenchScene",
    "Said",
    "Table",
    "benchmark_scenes",
    "bootstrap_interval",
    "evaluate",
    "format_report",
    "markdown_report",
    "methods_for",
    "plot_report",
]

METHODS = ("checked", "learned", "krreg", "nearest", "random")
OUTCOMES = ("correct", "unclear", "wrong", "none")
FORMS = ("type", "relation", "relations", "position")
#: What each relation becomes in a mirrored scene, where it changes (the engine's table).
MIRROR = {k: m for k, m in zip(RELATIONS, MIRRORED) if k != m}
SIGMAS = (0.1, 0.3, 1.0)
MARGINS = (0.05, 0.1, 0.2)


@dataclass(frozen=True)
class BenchScene:
    """One image's objects: normalised (x, y, w, h) boxes, labels and the annotated
    (subject, object, relation index) triples."""

    name: str
    boxes: np.ndarray
    labels: list[str]
    relations: frozenset[tuple[int, int, int]] = frozenset()

    def targets(self) -> list[int]:
        """Objects with at least one other object of their class."""
        count = Counter(self.labels)
        return [i for i, v in enumerate(self.labels) if count[v] > 1]

    def mirrored(self) -> BenchScene:
        """The scene flipped left to right (x -> 1 - x - w), nothing clipped: a box that
        reached past the right edge reaches past the left one (within the engine's
        `COORD_TOLERANCE`)."""
        b = self.boxes.copy()
        b[:, 0] = 1.0 - b[:, 0] - b[:, 2]
        return BenchScene(self.name + "~mirror", b, self.labels, self.relations)


@dataclass(frozen=True)
class Said:
    """What a method said for a target (a subset of `refexp.Expression`'s fields)."""

    target: int
    target_label: str
    relations: tuple[str, ...]
    reference: int | None
    reference_label: str | None
    text: str
    found: bool = True
    form: str = "relation"
    references: tuple[int, ...] = ()
    position: tuple[str, int] | None = None
    unique: bool = False

    def parts(
        self, mirrored: bool = False
    ) -> tuple[str, frozenset[tuple[str, int]], tuple[str, int] | None]:
        """The form, the (relation, reference) pairs and the position said; with
        ``mirrored``, what they become in the mirrored scene (left and right swapped)."""
        flip = MIRROR if mirrored else {}
        refs = self.references or ((self.reference,) if self.reference is not None else ())
        if len(refs) != len(self.relations):  # KRREG: several relations, one reference
            refs = refs[:1] * len(self.relations)
        pairs = frozenset((flip.get(r, r), int(v)) for r, v in zip(self.relations, refs))
        pos = self.position
        if pos is not None and mirrored:
            pos = ({"left": "right", "right": "left"}.get(pos[0], pos[0]), pos[1])
        return self.form, pairs, pos


def benchmark_scenes(images: Sequence[Any], merge_iou: float = 0.9) -> list[BenchScene]:
    """Scenes from `refexp.train.load_images(...)` output, near-duplicate boxes merged."""
    scenes = []
    for im in images:
        keep: list[int] = []
        alias: dict[int, int] = {}
        corners = to_xyxy(im.boxes, "xywh")
        for i in range(len(im.labels)):
            same = next(
                (
                    k
                    for k in keep
                    if im.labels[k] == im.labels[i]
                    and ious(corners[[k]], corners[i])[0] >= merge_iou
                ),
                None,
            )
            if same is None:
                alias[i] = len(keep)
                keep.append(i)
            else:
                alias[i] = alias[same]
        rels = frozenset(
            (alias[s], alias[o], r) for s, o, r in im.relations if alias[s] != alias[o]
        )
        boxes = np.asarray(im.boxes, dtype=np.float32)[keep].reshape(-1, 4)
        scenes.append(BenchScene(im.name, boxes, [im.labels[k] for k in keep], rels))
    return scenes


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
    model: Model, threshold: float = 0.5, method: str = "learned", margin: float | None = None
) -> Method:
    """What ``describe_all(method=...)`` says: the paper's method, or the checked speaker
    (whose check requires a lead of ``margin``, default `refexp.DEFAULT_CHECK_MARGIN`)."""
    from .api import describe_all

    check = DEFAULT_CHECK_MARGIN if margin is None else margin

    def run(scene: BenchScene, targets: Sequence[int]) -> dict[int, Said | None]:
        all_ = describe_all(
            scene.boxes,
            scene.labels,
            box_format="xywh",
            model=model,
            threshold=threshold,
            method=method,
            margin=check,
        )
        return {t: _from_expression(all_[t]) for t in targets}

    return run


def krreg(model: Model, threshold: float = 0.5) -> Method:
    from .api import describe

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
    check_margin: float | None = None,
) -> dict[str, Method]:
    """The benchmark's methods, every one taking its relations from ``model``."""
    makers: dict[str, Callable[[], Method]] = {
        "checked": lambda: described(model, threshold, "checked", check_margin),
        "learned": lambda: described(model, threshold),
        "krreg": lambda: krreg(model, threshold),
        "nearest": lambda: nearest(model),
        "random": lambda: random_relation(model, threshold=threshold),
    }
    unknown = sorted(set(names) - set(makers))
    if unknown:
        raise InputError(f"unknown methods {unknown}; choose from {', '.join(METHODS)}")
    return {n: makers[n]() for n in names}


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


def _describe_model(m: Model) -> dict[str, str]:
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
class _MethodTally:
    """Everything counted for one method of one table."""

    soft: Counter[str] = field(default_factory=Counter)
    strict: Counter[str] = field(default_factory=Counter)
    grid: Counter[tuple[float, float]] = field(default_factory=Counter)
    natural: Counter[str] = field(default_factory=Counter)
    said: Counter[str] = field(default_factory=Counter)
    said_match: Counter[str] = field(default_factory=Counter)
    mirror: Counter[str] = field(default_factory=Counter)
    forms: Counter[str] = field(default_factory=Counter)
    # Soft outcomes of the expressions the method marked unique.
    unique: Counter[str] = field(default_factory=Counter)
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
        }


def _judge_one(
    tally: _MethodTally,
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
            said, scene.boxes, scene.labels, box_format="xywh", model=judge, sigma=s, margin=0.0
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
    ok = flipped is not None and flipped.parts() == said.parts(mirrored=True)
    tally.mirror["same" if ok else "changed"] += 1
    return row


def evaluate(
    scenes: Sequence[BenchScene],
    tables: Sequence[Table],
    sigma: float = DEFAULT_SIGMA,
    margin: float = DEFAULT_MARGIN,
    dump: Callable[[dict[str, Any]], None] | None = None,
    progress: bool = False,
    resamples: int = 1000,
    seed: int = 0,
) -> dict[str, Any]:
    """Runs every table's methods on every target and judges them with both listeners.

    Returns the report: per table, the speaker's and the judge's hash and provenance, and per
    method the outcome percentages of each listener with 95 % bootstrap intervals on
    "correct", the soft listener's sensitivity to sigma and margin, naturalness, the
    relations said and mirror consistency.
    """
    names = [t.name for t in tables]
    if len(set(names)) != len(names):
        raise InputError(f"table names must differ, got {names}")
    tallies = {t.name: {m: _MethodTally() for m in t.methods} for t in tables}
    n_targets = n_scenes = 0
    iterator: Any = scenes
    if progress:
        from tqdm import tqdm

        iterator = tqdm(scenes, desc="scenes", unit="scene")
    for scene in iterator:
        targets = scene.targets()
        if not targets:
            continue
        n_scenes += 1
        n_targets += len(targets)
        mirrored = scene.mirrored()
        annotated = {t: {(o, r) for s, o, r in scene.relations if s == t} for t in targets}
        rows: dict[int, dict[str, Any]] = {t: {} for t in targets}
        for table in tables:
            for name, method in table.methods.items():
                tally = tallies[table.name][name]
                answers, flipped = method(scene, targets), method(mirrored, targets)
                before = (tally.soft["correct"], tally.strict["correct"])
                for t in targets:
                    rows[t][f"{table.name}/{name}"] = _judge_one(
                        tally,
                        scene,
                        t,
                        answers[t],
                        flipped[t],
                        annotated[t],
                        table.judge,
                        sigma,
                        margin,
                    )
                tally.per_scene.append(
                    (
                        len(targets),
                        tally.soft["correct"] - before[0],
                        tally.strict["correct"] - before[1],
                    )
                )
        if dump is not None:
            for t in targets:
                dump({"scene": scene.name, "target": t, "label": scene.labels[t], **rows[t]})
    return {
        "scenes": n_scenes,
        "targets": n_targets,
        "sigma": sigma,
        "margin": margin,
        "bootstrap": {"resamples": resamples, "seed": seed, "unit": "scene", "level": 0.95},
        "tables": {
            t.name: {
                "speaker": _describe_model(t.speaker),
                "judge": _describe_model(t.judge),
                "self_judged": t.self_judged,
                "methods": {m: tallies[t.name][m].report(resamples, seed) for m in t.methods},
            }
            for t in tables
        },
    }


def table_title(name: str, table: dict[str, Any]) -> str:
    """ "speaker <name> (<hash>), judged by <judge> (<hash>)", marked when self-judged."""
    sp, jd = table["speaker"], table["judge"]
    mark = "  [SELF-JUDGED]" if table["self_judged"] else ""
    return (
        f"speaker model: {name} ({sp['provenance']}, {sp['hash'][:12]}); "
        f"soft judge: {jd['provenance']} ({jd['hash'][:12]}){mark}"
    )


def format_report(report: dict[str, Any]) -> str:
    """The terminal tables: one per speaker model, both listeners, intervals, naturalness and
    mirror consistency."""
    lines = [
        f"{report['scenes']} scenes, {report['targets']} targets (objects sharing their class); "
        f"soft listener sigma={report['sigma']}, margin={report['margin']}; "
        "[95% bootstrap interval over scenes]",
    ]
    head = (
        f"{'method':10}{'listener':9}"
        + "".join(f"{o:>9}" for o in OUTCOMES)
        + f"{'  correct 95% CI':>18}{'natural':>9}{'by class':>9}{'mirror':>8}"
    )
    for name, table in report["tables"].items():
        lines += ["", table_title(name, table), head]
        for method, r in table["methods"].items():
            nat = r["naturalness"]
            for listener in ("soft", "strict"):
                pct = r[listener]
                lo, hi = r[f"{listener}_correct_ci95"]
                cells = (
                    "".join(f"{pct[o]:>8.1f}%" for o in OUTCOMES) + f"{f'[{lo:.1f}, {hi:.1f}]':>18}"
                )
                extra = (
                    f"{nat['exact_match']:>8.1f}%{nat['class_match']:>8.1f}%"
                    f"{r['mirror_changed']:>7.1f}%"
                    if listener == "soft"
                    else ""
                )
                lines.append(f"{method if listener == 'soft' else '':10}{listener:9}{cells}{extra}")
    lines += [
        "",
        "soft: P(REL | o, v) x proximity from the judge model; strict: the paper's rules. "
        "natural: the (relation, reference) said matches a person's annotation of the "
        "target; by class: up to the reference's class; mirror: answers that changed "
        "beyond left/right in the mirrored scene.",
    ]
    return "\n".join(lines)


GRID_COLUMNS = (
    "sigma=0.1,margin=0.1",
    "sigma=0.3,margin=0.05",
    "sigma=0.3,margin=0.1",
    "sigma=0.3,margin=0.2",
    "sigma=1.0,margin=0.1",
)


def markdown_report(report: dict[str, Any]) -> str:
    """The README's tables: per speaker model the outcomes under both listeners, with 95 %
    intervals on "correct", then the soft listener's sigma/margin grid. Each outcome table
    follows an ``<!-- eval-table: NAME -->`` marker, which the regression test reads."""

    def ci(r: dict[str, Any], listener: str) -> str:
        lo, hi = r[f"{listener}_correct_ci95"]
        return f"{r[listener]['correct']:.1f} [{lo:.1f}, {hi:.1f}]"

    out: list[str] = []
    for name, table in report["tables"].items():
        mark = " (self-judged)" if table["self_judged"] else ""
        out += [
            f"Speaker model **{name}** (`{table['speaker']['hash'][:12]}`), soft judge "
            f"`{table['judge']['hash'][:12]}`{mark}:",
            "",
            f"<!-- eval-table: {name} -->",
            "| method | soft: correct [95% CI] | unclear | wrong | none "
            "| strict: correct [95% CI] | unclear | wrong | natural | mirror changed |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for method, r in table["methods"].items():
            soft, strict = r["soft"], r["strict"]
            out.append(
                f"| {method} | {ci(r, 'soft')} | {soft['unclear']:.1f} | {soft['wrong']:.1f} "
                f"| {soft['none']:.1f} | {ci(r, 'strict')} | {strict['unclear']:.1f} "
                f"| {strict['wrong']:.1f} | {r['naturalness']['exact_match']:.1f} "
                f"| {r['mirror_changed']:.1f} |"
            )
        out.append("")
    out += [
        "Forms said, and the expressions marked unique (% of targets; of those, % soft correct):",
        "",
        "| table | method | type | relation | relations | position | unique "
        "| unique: soft correct |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, table in report["tables"].items():
        for method, r in table["methods"].items():
            f, u = r["forms"], r["unique"]
            out.append(
                f"| {name} | {method} | "
                + " | ".join(f"{f[k]:.1f}" for k in FORMS)
                + f" | {u['share']:.1f} | {u['soft_correct']:.1f} |"
            )
    out += [
        "",
        "Soft-listener correct % by sigma and margin (the default is sigma=0.3, m=0.1):",
        "",
        "| table | method | " + " | ".join(c.replace(",", ", ") for c in GRID_COLUMNS) + " |",
        "|---|---|" + "---|" * len(GRID_COLUMNS),
    ]
    for name, table in report["tables"].items():
        for method, r in table["methods"].items():
            g = r["soft_correct_by_sigma_margin"]
            out.append(
                f"| {name} | {method} | " + " | ".join(f"{g[c]:.1f}" for c in GRID_COLUMNS) + " |"
            )
    return "\n".join(out) + "\n"


def plot_report(report: dict[str, Any], path: str | Path) -> Path:
    """A bar chart: one row per speaker model, one column per listener, each method's
    correct / unclear / wrong / none shares."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise MissingExtraError("plotting", "viz") from e
    colours = {"correct": "#2e7d32", "unclear": "#f9a825", "wrong": "#c62828", "none": "#9e9e9e"}
    tables = report["tables"]
    fig, axes = plt.subplots(
        len(tables), 2, figsize=(11, 3.8 * len(tables)), sharey=True, squeeze=False
    )
    for row, (tname, table) in zip(axes, tables.items()):
        names = list(table["methods"])
        for ax, listener in zip(row, ("soft", "strict")):
            bottom = np.zeros(len(names))
            for o in OUTCOMES:
                vals = np.array([table["methods"][n][listener][o] for n in names])
                ax.bar(names, vals, bottom=bottom, color=colours[o], label=o)
                bottom += vals
            mark = " (self-judged)" if table["self_judged"] and listener == "soft" else ""
            ax.set_title(f"speaker: {tname} — {listener} listener{mark}", fontsize=10)
            ax.set_ylim(0, 100)
        row[0].set_ylabel("% of targets")
    axes[0][1].legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{report['targets']} ambiguous targets in {report['scenes']} scenes")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def write_dump(path: str | Path) -> tuple[Callable[[dict[str, Any]], None], Any]:
    """A JSON-lines writer for the per-target dump, and the file to close."""
    f = open(path, "w", encoding="utf-8")  # closed by the caller

    def write(row: dict[str, Any]) -> None:
        f.write(json.dumps(row) + "\n")

    return write, f
