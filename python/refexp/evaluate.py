"""The paper's user study as a benchmark: on real annotated scenes, does each method's
expression let a listener find the object, and does it say what people said?

* **Scenes**: each image's annotated objects (VRD or Visual Genome format). Boxes of one label
  overlapping with IoU >= 0.9 are merged into one object. The targets are the objects that
  share their class with another object: the ambiguous cases the paper studies.
* **Methods**: the learned method with the bundled model and with the authors' networks,
  KRREG, and two baselines. `nearest` takes the closest object as the reference (the paper's
  Figure 2); `random` picks a random candidate relation with p > T (seeded).
* **Judges** (`refexp.listen`): the soft listener (P from a model other than the one that
  produced the expression) and the strict one (the paper's rules). Each expression is
  correct, unclear or wrong, or there is none (KRREG can be silent).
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
from ._refexp import PHRASES, RELATIONS
from .errors import InputError
from .listen import DEFAULT_MARGIN, DEFAULT_SIGMA, _decide, resolve, resolve_strict
from .model import Model

__all__ = [
    "METHODS",
    "OUTCOMES",
    "BenchScene",
    "Said",
    "benchmark_scenes",
    "evaluate",
    "format_report",
    "plot_report",
]

METHODS = ("learned", "learned-authors", "krreg", "nearest", "random")
OUTCOMES = ("correct", "unclear", "wrong", "none")
MIRROR = {"right_of": "left_of", "left_of": "right_of"}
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
        b = self.boxes.copy()
        b[:, 0] = 1.0 - b[:, 0] - b[:, 2]
        return BenchScene(self.name + "~mirror", np.clip(b, 0.0, 1.0), self.labels, self.relations)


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
        e.target, e.target_label, tuple(e.relations), e.reference, e.reference_label, e.text, True
    )


def _said(scene: BenchScene, t: int, rel: int, ref: int) -> Said:
    lab = scene.labels[t].replace("_", " ")
    ref_lab = scene.labels[ref].replace("_", " ")
    return Said(t, lab, (RELATIONS[rel],), ref, ref_lab, f"the {lab} {PHRASES[rel]} the {ref_lab}")


Method = Callable[[BenchScene, Sequence[int]], dict[int, Said | None]]


def learned(model: Model, threshold: float = 0.5) -> Method:
    from . import describe_all

    def run(scene: BenchScene, targets: Sequence[int]) -> dict[int, Said | None]:
        all_ = describe_all(
            scene.boxes, scene.labels, box_format="xywh", model=model, threshold=threshold
        )
        return {t: _from_expression(all_[t]) for t in targets}

    return run


def krreg(model: Model, threshold: float = 0.5) -> Method:
    from . import describe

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


@dataclass
class _Tally:
    counts: dict[str, Counter[str]] = field(default_factory=dict)

    def add(self, key: str, outcome: str) -> None:
        self.counts.setdefault(key, Counter())[outcome] += 1

    def percent(self, key: str) -> dict[str, float]:
        c = self.counts.get(key, Counter())
        total = sum(c.values()) or 1
        return {o: 100.0 * c[o] / total for o in OUTCOMES}


def _outcome(res: Any, t: int) -> str:
    if res.unclear or res.referent is None:
        return "unclear"
    return "correct" if res.referent == t else "wrong"


def evaluate(
    scenes: Sequence[BenchScene],
    methods: dict[str, tuple[Method, Model | None]],
    sigma: float = DEFAULT_SIGMA,
    margin: float = DEFAULT_MARGIN,
    dump: Callable[[dict[str, Any]], None] | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Runs every method on every target and judges it.

    `methods` maps a name to (method, judge model for the soft listener, or None to skip the
    soft judge for it). Returns the report: counts, outcome percentages per judge, soft-judge
    sensitivity to sigma and margin, naturalness and mirror consistency.
    """
    soft, strict = _Tally(), _Tally()
    grid: dict[str, Counter[tuple[float, float]]] = {m: Counter() for m in methods}
    natural: dict[str, Counter[str]] = {m: Counter() for m in methods}
    said_rel: dict[str, Counter[str]] = {m: Counter() for m in methods}
    said_rel_match: dict[str, Counter[str]] = {m: Counter() for m in methods}
    mirror: dict[str, Counter[str]] = {m: Counter() for m in methods}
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
        for name, (method, judge) in methods.items():
            answers = method(scene, targets)
            flipped = method(mirrored, targets)
            for t in targets:
                said = answers[t]
                row: dict[str, Any] = {"text": said.text if said else ""}
                if said is None:
                    soft.add(name, "none")
                    strict.add(name, "none")
                    mirror[name]["same" if flipped[t] is None else "changed"] += 1
                    rows[t][name] = row
                    continue
                st = resolve_strict(said, scene.boxes, scene.labels, box_format="xywh")
                strict.add(name, _outcome(st, t))
                row["strict"] = _outcome(st, t)
                if judge is not None:
                    for s in SIGMAS if sigma in SIGMAS else (*SIGMAS, sigma):
                        res = resolve(
                            said,
                            scene.boxes,
                            scene.labels,
                            box_format="xywh",
                            model=judge,
                            sigma=s,
                            margin=0.0,
                        )
                        for m in MARGINS if margin in MARGINS else (*MARGINS, margin):
                            grid[name][(s, m)] += _outcome(_decide(res.scores, m), t) == "correct"
                        if s == sigma:
                            out = _outcome(_decide(res.scores, margin), t)
                            soft.add(name, out)
                            row["soft"] = out
                # Naturalness against the people's annotations of this target.
                if annotated[t]:
                    natural[name]["annotated"] += 1
                    rels = {RELATIONS.index(r) for r in said.relations}
                    exact = any((said.reference, r) in annotated[t] for r in rels)
                    ref_lab = scene.labels[said.reference] if said.reference is not None else None
                    by_class = any(
                        scene.labels[o] == ref_lab and r in rels for o, r in annotated[t]
                    )
                    natural[name]["exact"] += exact
                    natural[name]["class"] += by_class
                    for r in said.relations:
                        said_rel_match[name][r] += exact
                for r in said.relations:
                    said_rel[name][r] += 1
                other = flipped[t]
                want = tuple(MIRROR.get(r, r) for r in said.relations)
                ok = (
                    other is not None
                    and set(other.relations) == set(want)
                    and (other.reference == said.reference)
                )
                mirror[name]["same" if ok else "changed"] += 1
                rows[t][name] = row
        if dump is not None:
            for t in targets:
                dump({"scene": scene.name, "target": t, "label": scene.labels[t], **rows[t]})
    report: dict[str, Any] = {
        "scenes": n_scenes,
        "targets": n_targets,
        "sigma": sigma,
        "margin": margin,
        "methods": {},
    }
    for name, (_, judge) in methods.items():
        total = sum(strict.counts.get(name, Counter()).values()) or 1
        nat = natural[name]
        n_said = sum(said_rel[name].values()) or 1
        report["methods"][name] = {
            "soft": soft.percent(name) if judge is not None else None,
            "strict": strict.percent(name),
            "soft_correct_by_sigma_margin": {
                f"sigma={s},margin={m}": 100.0 * grid[name][(s, m)] / total
                for s in SIGMAS
                for m in MARGINS
            }
            if judge is not None
            else None,
            "naturalness": {
                "targets_with_annotations": nat["annotated"],
                "exact_match": 100.0 * nat["exact"] / (nat["annotated"] or 1),
                "class_match": 100.0 * nat["class"] / (nat["annotated"] or 1),
            },
            "relations_said": {r: 100.0 * said_rel[name][r] / n_said for r in RELATIONS},
            "exact_match_by_relation": {
                r: (100.0 * said_rel_match[name][r] / said_rel[name][r])
                if said_rel[name][r]
                else None
                for r in RELATIONS
            },
            "mirror_changed": 100.0 * mirror[name]["changed"] / (sum(mirror[name].values()) or 1),
        }
    return report


def format_report(report: dict[str, Any]) -> str:
    """The terminal table: outcomes per judge, naturalness, mirror consistency."""
    lines = [
        f"{report['scenes']} scenes, {report['targets']} targets (objects sharing their class); "
        f"soft judge sigma={report['sigma']}, margin={report['margin']}",
        "",
        f"{'method':17}{'judge':8}"
        + "".join(f"{o:>9}" for o in OUTCOMES)
        + f"{'natural':>9}{'by class':>9}{'mirror':>8}",
    ]
    for name, r in report["methods"].items():
        nat = r["naturalness"]
        for judge in ("soft", "strict"):
            pct = r[judge]
            cells = (
                "".join(f"{pct[o]:>8.1f}%" for o in OUTCOMES)
                if pct
                else f"{'(no judge model)':>36}"
            )
            extra = (
                f"{nat['exact_match']:>8.1f}%{nat['class_match']:>8.1f}%{r['mirror_changed']:>7.1f}%"
                if judge == "soft"
                else ""
            )
            lines.append(f"{name if judge == 'soft' else '':17}{judge:8}{cells}{extra}")
    lines += [
        "",
        "natural: the (relation, reference) said matches a person's annotation of the "
        "target; by class: up to the reference's class; mirror: answers that changed "
        "beyond left/right in the mirrored scene.",
    ]
    return "\n".join(lines)


def plot_report(report: dict[str, Any], path: str | Path) -> Path:
    """A bar chart: for each judge, each method's correct / unclear / wrong / none shares."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise InputError("--plot needs matplotlib: pip install 'refexp[viz]'") from e
    names = list(report["methods"])
    colours = {"correct": "#2e7d32", "unclear": "#f9a825", "wrong": "#c62828", "none": "#9e9e9e"}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, judge in zip(axes, ("soft", "strict")):
        bottom = np.zeros(len(names))
        for o in OUTCOMES:
            vals = np.array([(report["methods"][n][judge] or {}).get(o, math.nan) for n in names])
            ax.bar(names, np.nan_to_num(vals), bottom=bottom, color=colours[o], label=o)
            bottom += np.nan_to_num(vals)
        ax.set_title(f"{judge} listener")
        ax.set_ylim(0, 100)
        ax.tick_params(axis="x", rotation=20)
    axes[0].set_ylabel("% of targets")
    axes[1].legend(loc="upper right", fontsize=8)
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
