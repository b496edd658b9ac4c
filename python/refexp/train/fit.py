"""RPN and RIN in torch: the paper's architectures, Adam, dropout 0.2, early stopping on
validation accuracy, 10-fold cross-validation by image, export to refexp's weights format."""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..model import Model
from .data import RELATIONS
from .datasets import PairSet, split_by_image


@dataclass
class FitConfig:
    seed: int = 0
    lr: float = 1e-3
    batch_size: int = 64
    max_epochs: int = 300
    patience: int = 30
    dropout: float = 0.2
    # The paper also drops out RPN's 8 input coordinates. Measured on VRD (seed 0): with it,
    # validation accuracy falls from 54 % to 49 % and only 12 % of training pairs get a relation
    # with p > 0.5, so the learned method at T = 0.5 rarely says anything. Off by default.
    input_dropout: float = 0.0
    batchnorm: bool = False
    progress: bool = True


def _torch() -> Any:
    try:
        import torch
    except ImportError as e:  # pragma: no cover - the extra is installed in CI
        raise ImportError("training needs torch: pip install 'refexp[train]'") from e
    return torch


def build_rpn(cfg: FitConfig) -> Any:
    """8→32→16→6 with dropout before every hidden and the output layer (the paper), on the
    input only with ``input_dropout`` (see FitConfig); optional BatchNorm after each hidden
    ReLU (the authors' release)."""
    nn = _torch().nn
    d = cfg.dropout

    def bn(n: int) -> list[Any]:
        return [nn.BatchNorm1d(n, eps=1e-3)] if cfg.batchnorm else []

    return nn.Sequential(
        nn.Dropout(cfg.input_dropout),
        nn.Linear(8, 32),
        nn.ReLU(),
        *bn(32),
        nn.Dropout(d),
        nn.Linear(32, 16),
        nn.ReLU(),
        *bn(16),
        nn.Dropout(d),
        nn.Linear(16, 6),
    )


def build_rin(cfg: FitConfig) -> Any:
    """14→64→16→8→1 with ReLU and dropout after each hidden layer; sigmoid in the loss."""
    nn = _torch().nn
    d = cfg.dropout
    return nn.Sequential(
        nn.Linear(14, 64),
        nn.ReLU(),
        nn.Dropout(d),
        nn.Linear(64, 16),
        nn.ReLU(),
        nn.Dropout(d),
        nn.Linear(16, 8),
        nn.ReLU(),
        nn.Dropout(d),
        nn.Linear(8, 1),
    )


def predict(net: Any, x: np.ndarray, kind: str) -> np.ndarray:
    """Eval-mode outputs: RPN probabilities (M, 6) or RIN scores (M,)."""
    torch = _torch()
    net.eval()
    with torch.no_grad():
        z = net(torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)))
        out = torch.softmax(z, 1) if kind == "rpn" else torch.sigmoid(z[:, 0])
    result: np.ndarray = out.numpy()
    return result


def accuracy(kind: str, scores: np.ndarray, y: np.ndarray) -> float:
    if len(y) == 0:
        return float("nan")
    pred = scores.argmax(1) if kind == "rpn" else (scores > 0.5).astype(np.float32)
    return float((pred == y).mean())


def fit(kind: str, train: PairSet, val: PairSet, cfg: FitConfig) -> tuple[Any, dict[str, Any]]:
    """Trains one network, keeping the weights of the epoch with the best validation accuracy
    (stops after ``patience`` epochs without improvement). Seeded: same data, same weights."""
    torch = _torch()
    torch.manual_seed(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    net = build_rpn(cfg) if kind == "rpn" else build_rin(cfg)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, amsgrad=kind == "rpn")
    loss_fn = torch.nn.CrossEntropyLoss() if kind == "rpn" else torch.nn.BCEWithLogitsLoss()
    x = torch.from_numpy(train.x)
    y = torch.from_numpy(train.y)
    best: tuple[float, int, dict[str, Any] | None] = (-1.0, 0, None)
    for epoch in range(cfg.max_epochs):
        net.train()
        perm = torch.randperm(len(x), generator=gen)
        for k in range(0, len(x), cfg.batch_size):
            idx = perm[k : k + cfg.batch_size]
            if len(idx) < 2:
                continue
            opt.zero_grad()
            z = net(x[idx])
            loss = loss_fn(z, y[idx]) if kind == "rpn" else loss_fn(z[:, 0], y[idx])
            loss.backward()
            opt.step()
        acc = accuracy(kind, predict(net, val.x, kind), val.y)
        if acc > best[0]:
            best = (acc, epoch, {k: v.clone() for k, v in net.state_dict().items()})
        elif epoch - best[1] >= cfg.patience:
            break
    net.load_state_dict(best[2])
    net.eval()
    return net, {"best_epoch": best[1], "val_accuracy": best[0], "epochs_run": epoch + 1}


def layers_of(net: Any, final: str) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """Dense layers ``(weight (out, in), bias, activation)`` in eval form, each BatchNorm folded
    into the next Linear (BN(x) = a x + c ⇒ W' = W diag(a), b' = b + W c)."""
    torch = _torch()
    nn = torch.nn
    mods = [m for m in net if not isinstance(m, (nn.Dropout, nn.ReLU))]
    out: list[tuple[np.ndarray, np.ndarray, str]] = []
    pending = None
    for m in mods:
        if isinstance(m, nn.BatchNorm1d):
            a = (m.weight / torch.sqrt(m.running_var + m.eps)).detach().double().numpy()
            c = m.bias.detach().double().numpy() - a * m.running_mean.double().numpy()
            pending = (a, c)
        elif isinstance(m, nn.Linear):
            w = m.weight.detach().double().numpy()
            b = m.bias.detach().double().numpy()
            if pending is not None:
                a, c = pending
                b = b + w @ c
                w = w * a[None, :]
                pending = None
            out.append((w.astype(np.float32), b.astype(np.float32), "relu"))
    out[-1] = (out[-1][0], out[-1][1], final)
    return out


def to_model(rpn: Any, rin: Any, metadata: dict[str, str]) -> Model:
    return Model.from_layers(layers_of(rpn, "softmax"), layers_of(rin, "sigmoid"), metadata)


def confusion(kind: str, scores: np.ndarray, data: PairSet) -> list[list[int]]:
    """RPN: 6x6 (true relation × predicted); RIN: per relation [[TN, FP], [FN, TP]] flattened
    into 6 rows of 4."""
    if kind == "rpn":
        m = np.zeros((6, 6), dtype=int)
        for t, p in zip(data.y, scores.argmax(1)):
            m[int(t), int(p)] += 1
        return m.tolist()
    rows = []
    for r in range(6):
        sel = data.relation == r
        y, p = data.y[sel], scores[sel] > 0.5
        rows.append(
            [
                int(((y == 0) & ~p).sum()),
                int(((y == 0) & p).sum()),
                int(((y == 1) & ~p).sum()),
                int(((y == 1) & p).sum()),
            ]
        )
    return rows


@dataclass
class CVResult:
    kind: str
    folds: list[dict[str, float]] = field(default_factory=list)
    confusion: list[list[int]] | None = None

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind, "folds": self.folds}
        for part in ("train", "val", "test"):
            v = np.array([f[part] for f in self.folds])
            out[part] = {"mean": float(v.mean()), "std": float(v.std())}
        out["confusion"] = self.confusion
        return out


def cross_validate(kind: str, data: PairSet, folds: int, cfg: FitConfig) -> CVResult:
    """k-fold CV by image: fold k tests, fold k+1 validates (early stopping), the rest trains."""
    fold = split_by_image(data.image, folds, cfg.seed)
    res = CVResult(kind)
    total = None
    it: Any = range(folds)
    if cfg.progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"{kind.upper()} {folds}-fold CV", unit="fold")
    for k in it:
        test, val = fold == k, fold == (k + 1) % folds
        train = ~(test | val)
        net, info = fit(kind, data.subset(train), data.subset(val), cfg)
        accs = {
            part: accuracy(kind, predict(net, data.x[m], kind), data.y[m])
            for part, m in (("train", train), ("val", val), ("test", test))
        }
        res.folds.append({**accs, "best_epoch": float(info["best_epoch"])})
        cm = np.array(confusion(kind, predict(net, data.x[test], kind), data.subset(test)))
        total = cm if total is None else total + cm
    res.confusion = None if total is None else total.tolist()
    return res


def git_revision() -> str:
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            cwd=here,
            timeout=10,
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain"], capture_output=True, text=True, cwd=here, timeout=10
        ).stdout.strip()
        return (
            out.stdout.strip() + ("-dirty" if dirty else "") if out.returncode == 0 else "unknown"
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def metadata_for(info: dict[str, Any]) -> dict[str, str]:
    return {k: v if isinstance(v, str) else json.dumps(v, sort_keys=True) for k, v in info.items()}


__all__ = [
    "RELATIONS",
    "CVResult",
    "FitConfig",
    "accuracy",
    "build_rin",
    "build_rpn",
    "confusion",
    "cross_validate",
    "fit",
    "git_revision",
    "layers_of",
    "metadata_for",
    "predict",
    "to_model",
]
