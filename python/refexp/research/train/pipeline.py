"""The whole training job behind ``refexp train``: build the sets, cross-validate (the paper's
Table I), fit the final networks, test on the held-out split, compare with a peer model
(e.g. the authors' converted networks) on exactly the same test sets, export."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..._version import __version__
from ...data.annotations import RELATIONS, AnnotatedImage, detect_format, load_images, load_mapping
from ...model import Model
from .datasets import PairSet, rin_set, rpn_multilabel_set, rpn_set, split_by_image
from .fit import (
    FitConfig,
    accuracy,
    calibration_shifts,
    confusion,
    cross_validate,
    fit,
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


FRONT, BEHIND = RELATIONS.index("in_front_of"), RELATIONS.index("behind")


def depth_metrics(
    model: Model, images: list[AnnotatedImage], threshold: float = 0.5
) -> dict[str, Any]:
    """Front/behind on pairs people ordered (2.5VRD):

    * ``order_accuracy``: p(in front of) against p(behind), both orders of every pair with a
      clear label, next to the bottom-edge rule ("the box whose bottom edge is lower is
      closer", ``bottom_edge_rule``);
    * "said when true" at ``threshold`` over the same ordered pairs: ``recall`` (a true
      in_front_of / behind said) and ``precision`` (what is said is true);
    * ``said_on_same_distance``: how often either is said for pairs people judged "about the
      same distance"."""
    clear = [(im, i, j) for im in images for i, j, r in sorted(im.relations) if r == FRONT]
    same = [(im, i, j) for im in images for i, j, r in sorted(im.negatives) if r == FRONT]
    if not clear:
        return {"pairs": 0}

    def boxes(rows: list[tuple[AnnotatedImage, int, int]]) -> tuple[np.ndarray, np.ndarray]:
        a = np.array([im.boxes[i] for im, i, _ in rows], dtype=np.float32).reshape(-1, 4)
        b = np.array([im.boxes[j] for im, _, j in rows], dtype=np.float32).reshape(-1, 4)
        return a, b

    near, far = boxes(clear)  # near is in front of far
    p_nf = model.presence(near, far, box_format="xywh")
    p_fn = model.presence(far, near, box_format="xywh")
    order = np.concatenate([p_nf[:, FRONT] > p_nf[:, BEHIND], p_fn[:, BEHIND] > p_fn[:, FRONT]])
    bottom = (near[:, 1] + near[:, 3]) > (far[:, 1] + far[:, 3])
    p = np.concatenate([p_nf, p_fn])
    n = len(near)
    truth = np.concatenate([np.arange(2 * n) < n, np.arange(2 * n) >= n])  # front, behind
    said = np.concatenate([p[:, FRONT] > threshold, p[:, BEHIND] > threshold])
    tp = int((said & truth).sum())
    out = {
        "pairs": n,
        "same_distance_pairs": len(same),
        "order_accuracy": float(order.mean()),
        "bottom_edge_rule": float(bottom.mean()),
        "threshold": threshold,
        "recall": tp / max(int(truth.sum()), 1),
        "precision": tp / max(int(said.sum()), 1),
    }
    if same:
        a, b = boxes(same)
        ps = model.presence(a, b, box_format="xywh")
        out["said_on_same_distance"] = float(
            ((ps[:, FRONT] > threshold) | (ps[:, BEHIND] > threshold)).mean()
        )
    return out


def evaluate_on(model: Model, fmt: str, images: list[AnnotatedImage]) -> dict[str, Any]:
    """A model's test figures on one dataset's held-out images: relation accuracy for VRD /
    VG, depth order and front/behind said-when-true for 2.5VRD."""
    if fmt == "25vrd":
        return {"depth": depth_metrics(model, images)}
    rpn_test, rin_test = test_sets(images, 0)
    return evaluate_model(model, rpn_test, rin_test)


def _datasets(
    data: list[tuple[Path, str | None]], mapping: str | None
) -> list[tuple[Path, str, str]]:
    """(folder, format, mapping) per dataset: formats detected where not given; ``mapping``
    applies to the datasets of the format it declares, the others use their own."""
    declared = load_mapping(mapping).dataset if mapping else None
    out = []
    for path, fmt in data:
        f = fmt or detect_format(path)
        out.append((path, f, mapping if mapping and declared in (f, "") else f))
    return out


def run_training(
    data: Path | list[tuple[Path, str | None]],
    fmt: str | None = "vrd",
    out: Path | None = None,
    mapping: str | None = None,
    cv: int = 10,
    seed: int = 0,
    peer: Model | None = None,
    cfg: FitConfig | None = None,
    log: Any = sys.stderr,
) -> dict[str, Any]:
    """Builds the sets from one dataset folder or several (``[(folder, format or None)]``),
    cross-validates, fits the final networks, tests them (and ``peer``) on each dataset's
    held-out split, and exports the model to ``out``."""
    cfg = cfg or FitConfig(seed=seed)
    cfg.seed = seed
    sets = _datasets([(Path(data), fmt)] if isinstance(data, (str, Path)) else data, mapping)
    train_images: list[AnnotatedImage] = []
    tests: dict[str, list[AnnotatedImage]] = {}
    for path, f, m in sets:
        train_images += load_images(path, f, "train", m)
        tests[f] = tests.get(f, []) + load_images(path, f, "test", m)
    multi = cfg.rpn_output == "sigmoid"
    rpn_data = (
        rpn_multilabel_set(
            train_images, geometric=cfg.geometric_negatives, exclusive_plane=cfg.exclusive_plane
        )
        if multi
        else rpn_set(train_images, seed=seed)
    )
    rin_data = rin_set(train_images, seed=seed)
    names = "+".join(f for _, f, _ in sets)
    maps = "+".join(m for _, _, m in sets)
    report: dict[str, Any] = {
        "dataset": names,
        "data": [str(p) for p, _, _ in sets],
        "mapping": maps,
        "seed": seed,
        "rpn_output": cfg.rpn_output,
        "mirror": cfg.mirror,
        "images": {"train": len(train_images), "test": {k: len(v) for k, v in tests.items()}},
        "rpn_set": {"total": len(rpn_data), "per_relation": rpn_data.counts()},
        "rin_set": {
            "total": len(rin_data),
            "informative": int(rin_data.y.sum()),
            "uninformative": int(len(rin_data) - rin_data.y.sum()),
            "per_relation": rin_data.counts(),
        },
    }
    if multi:
        report["rpn_set"]["labels"] = {
            k: {
                "present": int((rpn_data.y[:, i] == 1).sum()),
                "absent": int((rpn_data.y[:, i] == 0).sum()),
            }
            for i, k in enumerate(RELATIONS)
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
    shift = None
    if multi and cfg.calibrate_precision is not None:
        # Front/behind: people's clear depth orders on the early-stopping images.
        held = {int(i) for i in np.unique(rpn_data.image[vfold == 0])}
        depth = [
            AnnotatedImage(im.name, im.width, im.height, im.boxes, im.labels, im.relations)
            for k, im in enumerate(train_images)
            if k in held and im.covers == frozenset({FRONT, BEHIND})
        ]
        if depth:
            ordered = rpn_multilabel_set(depth, mirror=False, geometric=False)
            shift = calibration_shifts(rpn, ordered, cfg.calibrate_precision)
            keep = np.isin(np.arange(len(RELATIONS)), [FRONT, BEHIND])
            shift = np.where(keep, shift, 0.0)
            rpn_info["calibration_shifts"] = dict(zip(RELATIONS, shift.tolist()))
    vfold = split_by_image(rin_data.image, 10, seed + 1)
    rin, rin_info = fit("rin", rin_data.subset(vfold != 0), rin_data.subset(vfold == 0), cfg)
    flags = f" --rpn-output {cfg.rpn_output}" + (" --mirror" if cfg.mirror else "")
    if multi:
        flags += " --exclusive-plane" if cfg.exclusive_plane else ""
        flags += f" --calibrate-precision {cfg.calibrate_precision or 0}"
    meta = {
        "source": f"refexp train --format {names} --mapping {maps} --seed {seed}{flags}",
        "dataset": names,
        "mapping": maps,
        "refexp_version": __version__,
    }
    model = to_model(rpn, rin, meta, cfg, shift)
    report["final"] = {"rpn": rpn_info, "rin": rin_info}
    report["test"] = {}
    for f, images in tests.items():
        ours = evaluate_on(model, f, images)
        if peer is not None and f != "25vrd":
            theirs = evaluate_on(peer, f, images)
            rpn_test = test_sets(images, 0)[0]
            ours_p = model_scores(model, rpn_test, "rpn").argmax(1)
            peer_p = model_scores(peer, rpn_test, "rpn").argmax(1)
            theirs["rpn_argmax_agreement_with_ours"] = float((ours_p == peer_p).mean())
        elif peer is not None:
            theirs = evaluate_on(peer, f, images)
        report["test"][f] = {"ours": ours, **({"peer": theirs} if peer is not None else {})}
    extra = metadata_for(
        {
            "metrics": {
                "cv": _cv_brief(report),
                "test": {
                    f: {
                        k: v
                        for k, v in r["ours"].items()
                        if k in ("rpn_accuracy", "rin_accuracy", "depth")
                    }
                    for f, r in report["test"].items()
                },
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
    for f, t in report["test"].items():
        lines.append("")
        lines.append(f"held-out test, {f} ({report['images']['test'][f]} images)")
        if "depth" in t["ours"]:
            lines.append(
                f"{'model':10}{'pairs':>7}{'order':>8}{'bottom-edge':>13}"
                f"{'recall@T':>10}{'precision@T':>13}"
            )
            for who in ("ours", "peer"):
                if who in t:
                    d = t[who]["depth"]
                    lines.append(
                        f"{who:10}{d['pairs']:>7}{100 * d['order_accuracy']:>8.1f}"
                        f"{100 * d['bottom_edge_rule']:>13.1f}{100 * d['recall']:>10.1f}"
                        f"{100 * d['precision']:>13.1f}"
                    )
            continue
        lines.append(f"{t['ours']['rpn_pairs']} RPN pairs, {t['ours']['rin_pairs']} RIN pairs")
        lines.append(
            f"{'model':10}{'RPN':>8}{'RIN':>8}   " + " ".join(f"{k:>12}" for k in RELATIONS)
        )
        for who in ("ours", "peer"):
            if who in t:
                r = t[who]
                per = " ".join(f"{100 * r['rpn_per_relation'][k]:>12.1f}" for k in RELATIONS)
                acc = f"{100 * r['rpn_accuracy']:>8.2f}{100 * r['rin_accuracy']:>8.2f}"
                lines.append(f"{who:10}{acc}   {per}")
        if "peer" in t:
            lines.append(
                f"RPN argmax agreement ours vs peer: "
                f"{100 * t['peer']['rpn_argmax_agreement_with_ours']:.1f} %"
            )
    return "\n".join(lines)
