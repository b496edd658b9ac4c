"""The whole training job behind ``refexp train``: build the sets, cross-validate (the paper's
Table I), fit the final networks, test on the held-out split, compare with a peer model
(e.g. the authors' converted networks) on exactly the same test sets, export."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..model import Model
from .data import RELATIONS, AnnotatedImage, load_images
from .datasets import PairSet, rin_set, rpn_set, split_by_image
from .fit import (
    FitConfig,
    accuracy,
    confusion,
    cross_validate,
    fit,
    git_revision,
    metadata_for,
    to_model,
)


def model_scores(model: Model, data: PairSet, kind: str) -> np.ndarray:
    """A refexp model's outputs on a set (through the Rust engine)."""
    if kind == "rpn":
        return model.presence(data.x[:, :4], data.x[:, 4:8], box_format="xywh")
    rel = data.x[:, 8:].argmax(1)
    return model.informativeness(data.x[:, :4], data.x[:, 4:8], rel, box_format="xywh")


def evaluate_model(model: Model, rpn_test: PairSet, rin_test: PairSet) -> dict[str, Any]:
    """Accuracy, per-relation accuracy and confusion of any refexp model on the given sets."""
    p = model_scores(model, rpn_test, "rpn")
    c = model_scores(model, rin_test, "rin")
    per = {
        k: accuracy("rpn", p[rpn_test.y == i], rpn_test.y[rpn_test.y == i])
        for i, k in enumerate(RELATIONS)
    }
    return {
        "rpn_accuracy": accuracy("rpn", p, rpn_test.y),
        "rpn_per_relation": per,
        "rpn_confusion": confusion("rpn", p, rpn_test),
        "rin_accuracy": accuracy("rin", c, rin_test.y),
        "rin_confusion": confusion("rin", c, rin_test),
        "rpn_pairs": len(rpn_test),
        "rin_pairs": len(rin_test),
    }


def test_sets(images: list[AnnotatedImage], seed: int) -> tuple[PairSet, PairSet]:
    """Held-out sets: every annotated test triple for RPN (unbalanced, no mirroring) and a
    balanced RIN set without mirroring."""
    return (
        rpn_set(images, seed=seed, mirror=False, balance=False),
        rin_set(images, seed=seed, mirror=False, balance=True),
    )


def run_training(
    data: Path,
    fmt: str = "vrd",
    out: Path | None = None,
    mapping: str | None = None,
    cv: int = 10,
    seed: int = 0,
    peer: Model | None = None,
    cfg: FitConfig | None = None,
    log: Any = sys.stderr,
) -> dict[str, Any]:
    cfg = cfg or FitConfig(seed=seed)
    cfg.seed = seed
    train_images = load_images(data, fmt, "train", mapping)
    test_images = load_images(data, fmt, "test", mapping)
    rpn_data = rpn_set(train_images, seed=seed)
    rin_data = rin_set(train_images, seed=seed)
    report: dict[str, Any] = {
        "dataset": fmt,
        "data": str(data),
        "mapping": mapping or fmt,
        "seed": seed,
        "images": {"train": len(train_images), "test": len(test_images)},
        "rpn_set": {"total": len(rpn_data), "per_relation": rpn_data.counts()},
        "rin_set": {
            "total": len(rin_data),
            "informative": int(rin_data.y.sum()),
            "uninformative": int(len(rin_data) - rin_data.y.sum()),
            "per_relation": rin_data.counts(),
        },
    }
    print(f"RPN set: {report['rpn_set']}\nRIN set: {report['rin_set']}", file=log)
    if cv > 1:
        report["cv"] = {
            "folds": cv,
            "rpn": cross_validate("rpn", rpn_data, cv, cfg).summary(),
            "rin": cross_validate("rin", rin_data, cv, cfg).summary(),
        }
    # Final networks: all training images, 10 % of them (by image) for early stopping.
    vfold = split_by_image(rpn_data.image, 10, seed + 1)
    rpn, rpn_info = fit("rpn", rpn_data.subset(vfold != 0), rpn_data.subset(vfold == 0), cfg)
    vfold = split_by_image(rin_data.image, 10, seed + 1)
    rin, rin_info = fit("rin", rin_data.subset(vfold != 0), rin_data.subset(vfold == 0), cfg)
    rpn_test, rin_test = test_sets(test_images, seed)
    meta = {
        "source": f"refexp train --format {fmt} --mapping {mapping or fmt} --seed {seed}",
        "dataset": fmt,
        "mapping": mapping or fmt,
        "git_revision": git_revision(),
    }
    model = to_model(rpn, rin, meta)
    report["final"] = {"rpn": rpn_info, "rin": rin_info}
    report["test"] = {"ours": evaluate_model(model, rpn_test, rin_test)}
    if peer is not None:
        theirs = evaluate_model(peer, rpn_test, rin_test)
        ours_p = model_scores(model, rpn_test, "rpn").argmax(1)
        peer_p = model_scores(peer, rpn_test, "rpn").argmax(1)
        theirs["rpn_argmax_agreement_with_ours"] = float((ours_p == peer_p).mean())
        report["test"]["peer"] = theirs
    extra = metadata_for(
        {
            "metrics": {
                "cv": _cv_brief(report),
                "test": {k: report["test"]["ours"][k] for k in ("rpn_accuracy", "rin_accuracy")},
            },
            "rpn_set": report["rpn_set"],
            "rin_set": report["rin_set"],
        }
    )
    model = Model.from_bytes(model.to_bytes(extra))
    if out is not None:
        model.save(out)
        report["model"] = str(out)
    report["_model"] = model
    return report


def _cv_brief(report: dict[str, Any]) -> dict[str, Any]:
    cv = report.get("cv")
    if not cv:
        return {}
    return {net: {p: cv[net][p] for p in ("train", "val", "test")} for net in ("rpn", "rin")}


def format_table(report: dict[str, Any]) -> str:
    """Table I-style text: CV train / val / test mean ± std, then held-out test accuracy."""
    lines = []
    cv = report.get("cv")
    if cv:
        lines.append(
            f"{cv['folds']}-fold cross-validation ({report['dataset']}, mapping "
            f"{report['mapping']}): accuracy mean ± std"
        )
        lines.append(f"{'':6}{'train':>18}{'validation':>18}{'test':>18}")
        for net in ("rpn", "rin"):
            cells = "".join(
                f"{100 * cv[net][p]['mean']:>10.2f} ± {100 * cv[net][p]['std']:4.2f}"
                for p in ("train", "val", "test")
            )
            lines.append(f"{net.upper():6}{cells}")
    t = report["test"]
    lines.append("")
    lines.append(
        f"held-out test ({report['images']['test']} images): "
        f"{t['ours']['rpn_pairs']} RPN pairs, {t['ours']['rin_pairs']} RIN pairs"
    )
    lines.append(f"{'model':10}{'RPN':>8}{'RIN':>8}   " + " ".join(f"{k:>12}" for k in RELATIONS))
    for who in ("ours", "peer"):
        if who in t:
            r = t[who]
            per = " ".join(f"{100 * r['rpn_per_relation'][k]:>12.1f}" for k in RELATIONS)
            lines.append(
                f"{who:10}{100 * r['rpn_accuracy']:>8.2f}{100 * r['rin_accuracy']:>8.2f}   {per}"
            )
    if "peer" in t:
        lines.append(
            f"RPN argmax agreement ours vs peer: "
            f"{100 * t['peer']['rpn_argmax_agreement_with_ours']:.1f} %"
        )
    return "\n".join(lines)
