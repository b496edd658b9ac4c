"""RPN and RIN in torch: the paper's architectures, Adam, dropout 0.2, early stopping on
validation accuracy, 10-fold cross-validation by image, export to refexp's weights format."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...data.annotations import RELATIONS
from ...model import Model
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
    #: RPN's output: "softmax" (the paper: one relation per pair) or "sigmoid" (multi-label,
    #: trained with a masked binary cross-entropy on the labels a row has).
    rpn_output: str = "softmax"
    #: Tie the weights so that both networks are mirror-equivariant by construction (see
    #: `MirrorNet`); exported with the metadata ``mirror=equivariant``.
    mirror: bool = False
    #: Sigmoid RPN: weight each relation's positives by its negatives / positives.
    balance_labels: bool = True
    #: Sigmoid RPN: mark the absences the box centres prove (`GEOMETRIC_NEGATIVES`).
    geometric_negatives: bool = True
    #: Sigmoid RPN: an annotated in-plane relation excludes the other three in-plane ones.
    exclusive_plane: bool = False
    #: Sigmoid RPN: after training, raise each relation's decision point so that "p > 0.5"
    #: reaches this precision on the validation images (None: leave it at the balanced point).
    calibrate_precision: float | None = 0.9
    #: Widths of the hidden layers (the paper's by default).
    rpn_hidden: tuple[int, ...] = (32, 16)
    rin_hidden: tuple[int, ...] = (64, 16, 8)


def _torch() -> Any:
    try:
        import torch
    except ImportError as e:  # pragma: no cover - the extra is installed in CI
        raise ImportError("training needs torch: pip install 'refexp[train]'") from e
    return torch


#: Positions of the x and w coordinates of the two boxes in a network's input, and of the
#: right/left entries of the one-hot relation (RIN's inputs 8..13).
_X, _W = (0, 4), (2, 6)
_RIGHT, _LEFT = RELATIONS.index("right_of"), RELATIONS.index("left_of")
_FRONT, _BEHIND = RELATIONS.index("in_front_of"), RELATIONS.index("behind")


class MirrorNet:
    """An MLP whose weights are tied so that mirroring the input (x -> 1 - x - w for both
    boxes, and the one-hot relation's left <-> right) swaps RPN's left/right outputs and
    leaves everything else as it was, exactly (in exact arithmetic; in float32 to rounding).

    * First layer: units in pairs (k, k'). Unit k' computes what unit k computes on the
      mirrored input: its x weights are negated, its w weights become w - x, its bias gains
      both x weights, and its one-hot left/right weights are swapped. Mirroring the input
      therefore swaps the two halves.
    * Hidden layers: weights ``[[A, B], [B, A]]`` and biases ``[c, c]``, which commute with
      swapping the halves.
    * Output: a left/right pair of rows ``[a, b]`` / ``[b, a]`` with one bias; every other
      row ``[g, g]``.

    The result is a plain MLP of the same widths (``dense()`` gives its layers), so the
    engine runs it at no extra cost.
    """

    def __init__(self, sizes: list[int], one_hot: int, outputs: str, dropout: float) -> None:
        torch = _torch()
        nn = torch.nn
        if any(n % 2 for n in sizes[1:-1]):
            raise ValueError(f"a mirror-tied network needs even hidden widths, got {sizes}")
        self.sizes, self.one_hot, self.outputs = sizes, one_hot, outputs
        self.module = nn.Module()
        self.module.first = nn.Linear(sizes[0], sizes[1] // 2)
        self.module.hidden = nn.ModuleList(
            [nn.Linear(a, b // 2) for a, b in zip(sizes[1:-2], sizes[2:-1])]
        )
        half = sizes[-2] // 2
        self.pair = outputs == "rpn"
        rows = len(RELATIONS) - 1 if self.pair else 1  # one row for right/left
        self.module.out = nn.Linear(half, rows)
        if self.pair:  # the right row's weights on the second half (the left row's on the first)
            self.module.cross = nn.Parameter(torch.zeros(half, dtype=torch.float32))
        self.dropout = nn.Dropout(dropout)

    # torch.nn.Module-like surface used by `fit`.
    def parameters(self) -> Any:
        return self.module.parameters()

    def state_dict(self) -> Any:
        return self.module.state_dict()

    def load_state_dict(self, state: Any) -> None:
        self.module.load_state_dict(state)

    def train(self) -> None:
        self.module.train()
        self.dropout.train()

    def eval(self) -> None:
        self.module.eval()
        self.dropout.eval()

    def dense(self) -> list[tuple[Any, Any]]:
        """The full (weight (out, in), bias) of every layer, as torch tensors."""
        torch = _torch()
        m = self.module
        w, b = m.first.weight, m.first.bias
        wm = w.clone()
        bm = b.clone()
        for x, width in zip(_X, _W):
            wm[:, x] = -w[:, x]
            wm[:, width] = w[:, width] - w[:, x]
            bm = bm + w[:, x]
        if self.one_hot:
            wm[:, 8 + _RIGHT], wm[:, 8 + _LEFT] = w[:, 8 + _LEFT], w[:, 8 + _RIGHT]
        layers = [(torch.cat([w, wm]), torch.cat([b, bm]))]
        for lin in m.hidden:
            n_in = lin.weight.shape[1]
            a, bb = lin.weight[:, : n_in // 2], lin.weight[:, n_in // 2 :]
            full = torch.cat([torch.cat([a, bb], 1), torch.cat([bb, a], 1)], 0)
            layers.append((full, torch.cat([lin.bias, lin.bias])))
        g, c = m.out.weight, m.out.bias
        if not self.pair:
            return [*layers, (torch.cat([g, g], 1), c)]
        # Row 0 of `out` with `cross` is the right/left pair; rows 1.. are the other four.
        a, bb = g[0], m.cross
        rows, bias = [], []
        sym = iter(range(1, g.shape[0]))
        for r in range(len(RELATIONS)):
            if r == _RIGHT:
                rows.append(torch.cat([a, bb]))
                bias.append(c[0])
            elif r == _LEFT:
                rows.append(torch.cat([bb, a]))
                bias.append(c[0])
            else:
                k = next(sym)
                rows.append(torch.cat([g[k], g[k]]))
                bias.append(c[k])
        return [*layers, (torch.stack(rows), torch.stack(bias))]

    def __call__(self, x: Any) -> Any:
        torch = _torch()
        layers = self.dense()
        h = x
        for k, (w, b) in enumerate(layers):
            h = h @ w.T + b
            if k + 1 < len(layers):
                h = self.dropout(torch.relu(h))
        return h


def build_rpn(cfg: FitConfig) -> Any:
    """8→32→16→6 with dropout before every hidden and the output layer (the paper), on the
    input only with ``input_dropout`` (see FitConfig); optional BatchNorm after each hidden
    ReLU (the authors' release)."""
    nn = _torch().nn
    d = cfg.dropout
    sizes = [8, *cfg.rpn_hidden, 6]
    if cfg.mirror:
        if cfg.batchnorm or cfg.input_dropout:
            raise ValueError("a mirror-tied RPN has no BatchNorm and no input dropout")
        return MirrorNet(sizes, 0, "rpn", d)

    def bn(n: int) -> list[Any]:
        return [nn.BatchNorm1d(n, eps=1e-3)] if cfg.batchnorm else []

    mods: list[Any] = [nn.Dropout(cfg.input_dropout)]
    for a, b in zip(sizes[:-2], sizes[1:-1]):
        mods += [nn.Linear(a, b), nn.ReLU(), *bn(b), nn.Dropout(d)]
    return nn.Sequential(*mods, nn.Linear(sizes[-2], sizes[-1]))


def build_rin(cfg: FitConfig) -> Any:
    """14→64→16→8→1 with ReLU and dropout after each hidden layer; sigmoid in the loss."""
    nn = _torch().nn
    d = cfg.dropout
    sizes = [14, *cfg.rin_hidden, 1]
    if cfg.mirror:
        return MirrorNet(sizes, len(RELATIONS), "rin", d)
    mods: list[Any] = []
    for a, b in zip(sizes[:-2], sizes[1:-1]):
        mods += [nn.Linear(a, b), nn.ReLU(), nn.Dropout(d)]
    return nn.Sequential(*mods, nn.Linear(sizes[-2], sizes[-1]))


def predict(net: Any, x: np.ndarray, kind: str, rpn_output: str = "softmax") -> np.ndarray:
    """Eval-mode outputs: RPN probabilities (M, 6) or RIN scores (M,)."""
    torch = _torch()
    net.eval()
    with torch.no_grad():
        z = net(torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)))
        if kind == "rpn":
            out = torch.softmax(z, 1) if rpn_output == "softmax" else torch.sigmoid(z)
        else:
            out = torch.sigmoid(z[:, 0])
    result: np.ndarray = out.numpy()
    return result


def accuracy(kind: str, scores: np.ndarray, y: np.ndarray) -> float:
    """RPN: six-way argmax accuracy against relation indices, or, for multi-label targets
    (M, 6) with NaN for unknown, the share of known labels that p > 0.5 gets right. RIN:
    binary accuracy at 0.5."""
    if len(y) == 0:
        return float("nan")
    if kind == "rpn" and y.ndim == 2:
        known = ~np.isnan(y)
        return float(((scores > 0.5) == (y == 1))[known].mean()) if known.any() else float("nan")
    pred = scores.argmax(1) if kind == "rpn" else (scores > 0.5).astype(np.float32)
    return float((pred == y).mean())


def _loss(kind: str, cfg: FitConfig, train: PairSet) -> Any:
    """The loss: cross-entropy for a softmax RPN, binary cross-entropy for RIN, and for a
    sigmoid RPN a binary cross-entropy over the known labels, each relation's positives
    weighted by its negatives / positives (so p = 0.5 is its balanced decision point)."""
    torch = _torch()
    if kind == "rin":
        bce = torch.nn.BCEWithLogitsLoss()
        return lambda z, y: bce(z[:, 0], y)
    if cfg.rpn_output == "softmax":
        return torch.nn.CrossEntropyLoss()
    pos = np.nansum(train.y == 1, axis=0)
    neg = np.nansum(train.y == 0, axis=0)
    ratio = neg / np.maximum(pos, 1) if cfg.balance_labels else np.ones(6)
    weight = torch.from_numpy(ratio.astype(np.float32))
    bce = torch.nn.BCEWithLogitsLoss(pos_weight=weight, reduction="none")

    def masked(z: Any, y: Any) -> Any:
        known = ~torch.isnan(y)
        loss = bce(z, torch.nan_to_num(y))
        return (loss * known).sum() / known.sum().clamp(min=1)

    return masked


def fit(kind: str, train: PairSet, val: PairSet, cfg: FitConfig) -> tuple[Any, dict[str, Any]]:
    """Trains one network, keeping the weights of the epoch with the best validation accuracy
    (stops after ``patience`` epochs without improvement). Seeded: same data, same weights."""
    torch = _torch()
    torch.manual_seed(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    net = build_rpn(cfg) if kind == "rpn" else build_rin(cfg)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, amsgrad=kind == "rpn")
    loss_fn = _loss(kind, cfg, train)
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
            loss = loss_fn(net(x[idx]), y[idx])
            loss.backward()
            opt.step()
        acc = accuracy(kind, predict(net, val.x, kind, cfg.rpn_output), val.y)
        if acc > best[0]:
            best = (acc, epoch, {k: v.clone() for k, v in net.state_dict().items()})
        elif epoch - best[1] >= cfg.patience:
            break
    net.load_state_dict(best[2])
    net.eval()
    return net, {"best_epoch": best[1], "val_accuracy": best[0], "epochs_run": epoch + 1}


def calibration_shifts(net: Any, val: PairSet, precision: float) -> np.ndarray:
    """Per relation, the smallest logit shift (>= 0) after which "p > 0.5" reaches
    ``precision`` on the known labels of ``val`` (a multi-label RPN set); where no shift
    reaches it, the shift of the best precision that keeps half the recall."""
    torch = _torch()
    net.eval()
    with torch.no_grad():
        z = net(torch.from_numpy(np.ascontiguousarray(val.x))).numpy().astype(np.float64)
    shifts = np.zeros(len(RELATIONS))
    for r in range(len(RELATIONS)):
        known = ~np.isnan(val.y[:, r])
        zr, yr = z[known, r], val.y[known, r] == 1
        if yr.sum() == 0:
            continue
        order = np.argsort(-zr, kind="stable")  # predicting the top k as present, for every k
        tp = np.cumsum(yr[order])
        prec = tp / np.arange(1, len(order) + 1)
        recall = tp / yr.sum()
        ok = np.nonzero(prec >= precision)[0]
        if len(ok):
            k = int(ok.max())  # the most predicted while the precision holds
        else:
            half = np.nonzero(recall >= 0.5)[0]
            k = int(half[np.argmax(prec[half])]) if len(half) else len(order) - 1
        # Shift so that exactly the top k + 1 stay above 0 (midway to the next logit).
        edge = zr[order[k]] if k + 1 >= len(order) else 0.5 * (zr[order[k]] + zr[order[k + 1]])
        shifts[r] = max(0.0, float(edge))
    # Converse pairs share a shift: left/right (which keeps a mirror-tied network
    # equivariant) and front/behind (which keeps p(front) against p(behind), the depth
    # order, as trained).
    for a, b in ((_RIGHT, _LEFT), (_FRONT, _BEHIND)):
        shifts[a] = shifts[b] = max(shifts[a], shifts[b])
    return shifts


def layers_of(net: Any, final: str) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """Dense layers ``(weight (out, in), bias, activation)`` in eval form, each BatchNorm folded
    into the next Linear (BN(x) = a x + c ⇒ W' = W diag(a), b' = b + W c)."""
    torch = _torch()
    nn = torch.nn
    if isinstance(net, MirrorNet):
        with torch.no_grad():
            dense = [
                (w.detach().numpy().astype(np.float32), b.detach().numpy().astype(np.float32))
                for w, b in net.dense()
            ]
        return [(w, b, "relu") for w, b in dense[:-1]] + [(*dense[-1], final)]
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


def to_model(
    rpn: Any,
    rin: Any,
    metadata: dict[str, str],
    cfg: FitConfig | None = None,
    rpn_shift: np.ndarray | None = None,
) -> Model:
    """The refexp model of two trained networks (RPN's output kind and the mirror tie from
    ``cfg``, declared in the metadata); ``rpn_shift`` is subtracted from RPN's output
    logits (see `calibration_shifts`)."""
    cfg = cfg or FitConfig()
    meta = {**metadata, "rpn_output": cfg.rpn_output}
    if cfg.mirror:
        meta["mirror"] = "equivariant"
    rpn_layers = layers_of(rpn, cfg.rpn_output)
    if rpn_shift is not None:
        w, b, act = rpn_layers[-1]
        rpn_layers[-1] = (w, (b - rpn_shift).astype(np.float32), act)
        meta["rpn_calibration"] = ",".join(f"{v:.4f}" for v in rpn_shift)
    return Model.from_layers(rpn_layers, layers_of(rin, "sigmoid"), meta)


def confusion(kind: str, scores: np.ndarray, data: PairSet) -> list[list[int]]:
    """RPN: 6x6 (true relation × predicted); RIN: per relation [[TN, FP], [FN, TP]] flattened
    into 6 rows of 4."""
    if kind == "rpn":
        m = np.zeros((6, 6), dtype=int)
        for t, p in zip(data.relation, scores.argmax(1)):
            if t >= 0:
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
        out = cfg.rpn_output
        accs = {
            part: accuracy(kind, predict(net, data.x[m], kind, out), data.y[m])
            for part, m in (("train", train), ("val", val), ("test", test))
        }
        res.folds.append({**accs, "best_epoch": float(info["best_epoch"])})
        cm = np.array(confusion(kind, predict(net, data.x[test], kind, out), data.subset(test)))
        total = cm if total is None else total + cm
    res.confusion = None if total is None else total.tolist()
    return res


def metadata_for(info: dict[str, Any]) -> dict[str, str]:
    return {k: v if isinstance(v, str) else json.dumps(v, sort_keys=True) for k, v in info.items()}


__all__ = [
    "RELATIONS",
    "CVResult",
    "FitConfig",
    "MirrorNet",
    "accuracy",
    "build_rin",
    "build_rpn",
    "calibration_shifts",
    "confusion",
    "cross_validate",
    "fit",
    "layers_of",
    "metadata_for",
    "predict",
    "to_model",
]
