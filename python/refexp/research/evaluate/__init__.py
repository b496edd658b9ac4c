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

from collections.abc import Callable, Sequence
from typing import Any

from ...errors import InputError
from ...listen import DEFAULT_MARGIN, DEFAULT_SIGMA
from .methods import Method, described, krreg, methods_for, nearest, random_relation
from .report import format_report, markdown_report, plot_report, table_title, write_dump
from .scenes import FORMS, METHODS, OUTCOMES, BenchScene, Said, benchmark_scenes
from .tally import MethodTally, Table, bootstrap_interval, judge_one, model_info

__all__ = [
    "FORMS",
    "METHODS",
    "OUTCOMES",
    "BenchScene",
    "Method",
    "Said",
    "Table",
    "benchmark_scenes",
    "bootstrap_interval",
    "described",
    "evaluate",
    "format_report",
    "krreg",
    "markdown_report",
    "methods_for",
    "nearest",
    "plot_report",
    "random_relation",
    "table_title",
    "write_dump",
]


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
    tallies = {t.name: {m: MethodTally() for m in t.methods} for t in tables}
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
                    rows[t][f"{table.name}/{name}"] = judge_one(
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
                "speaker": model_info(t.speaker),
                "judge": model_info(t.judge),
                "self_judged": t.self_judged,
                "methods": {m: tallies[t.name][m].report(resamples, seed) for m in t.methods},
            }
            for t in tables
        },
    }
