"""How much evaluation exact pruning could save the paper's (learned) method: counts, not
times, on the scenes and targets of ``benches/peers.py``.

For each target of each scene (N objects, about N/3 classes), with the bundled model and the
default threshold, it counts what ``refexp.describe(method="learned")`` must evaluate, and what
two exact ways of pruning would leave:

* **RIN for the target's candidates.** Every candidate (t, r, j) gets its informativeness,
  because step 5 says the most informative one that survives. A candidate can be passed over
  without its score only when it is known to be ambiguous without any score: some other object
  of the target's class has references for r, all of them of j's class (and none the target),
  so it keeps one of them whatever RIN says. The rest need their scores (to be ordered, or as
  the fallback when nothing survives). Counted in blocks of 8 lanes (AVX2).
* **RPN for the distractors' rows.** Each other object u of the target's class needs its
  presences against every object, whose references for a relation decide whether it makes a
  candidate ambiguous. The lazier way: for each candidate tried (best first, as the method
  tries them), u's presences against the objects of the candidate's reference class alone,
  in one block, and u's whole row only when one of them passes.

    python benches/pruning.py            # N = 20 and 100
    python benches/pruning.py --n 20

The method's own choice is untouched by this script: it recomputes the steps from the model's
presences and informativeness (``Model.presence``, ``Model.informativeness``).
"""

from __future__ import annotations

import argparse

import numpy as np
from peers import scene

import refexp

LANES = 8


def blocks(k: int) -> int:
    return -(-k // LANES)


def count(n: int, scenes: int = 20, threshold: float = 0.5) -> dict[str, float]:
    model = refexp.Model.default()
    tot = dict.fromkeys(
        (
            "candidates",
            "rin_blocks",
            "known_ambiguous",
            "rin_blocks_pruned",
            "distractors",
            "rpn_blocks",
            "rpn_blocks_lazy",
            "whole_rows_lazy",
            "tried",
        ),
        0.0,
    )
    calls = 0
    for seed in range(scenes):
        boxes, labels = scene(n, seed)
        i, j = np.repeat(np.arange(n), n), np.tile(np.arange(n), n)
        p = model.presence(boxes[i], boxes[j]).reshape(n, n, 6) > threshold
        for t in range(n):
            calls += 1
            cands = [(r, v) for v in range(n) if v != t for r in range(6) if p[t, v, r]]
            others = [u for u in range(n) if u != t and labels[u] == labels[t]]
            refs = {
                u: [[v for v in range(n) if v != u and p[u, v, r]] for r in range(6)]
                for u in others
            }
            fit = {c: {v for v in range(n) if v != t and labels[v] == c} for c in set(labels)}
            tot["candidates"] += len(cands)
            tot["rin_blocks"] += blocks(len(cands))
            tot["distractors"] += len(others)
            tot["rpn_blocks"] += len(others) * blocks(n)
            known = [
                any(refs[u][r] and set(refs[u][r]) <= fit[labels[v]] for u in others)
                for r, v in cands
            ]
            tot["known_ambiguous"] += sum(known)
            tot["rin_blocks_pruned"] += blocks(len(cands) - sum(known))
            if not cands:
                continue
            c = model.informativeness(
                boxes[[t] * len(cands)], boxes[[v for _, v in cands]], [r for r, _ in cands]
            )
            # Step 5's order: the most informative first, the earlier candidate on a tie.
            order = sorted(range(len(cands)), key=lambda k: (-c[k], k))
            whole: set[int] = set()
            asked: set[tuple[int, str]] = set()
            for k in order:
                r, v = cands[k]
                tot["tried"] += 1
                f = fit[labels[v]]
                ambiguous = False
                for u in others:
                    if u not in whole:
                        if (u, labels[v]) not in asked:
                            asked.add((u, labels[v]))
                            tot["rpn_blocks_lazy"] += blocks(len(f - {u}))
                        if not any(p[u, x, r] for x in f if x != u):
                            continue
                        whole.add(u)
                        tot["rpn_blocks_lazy"] += blocks(n)
                    mine = refs[u][r]
                    if mine and set(mine) <= f:
                        ambiguous = True
                        break
                    if set(mine) & f:
                        s = model.informativeness(
                            boxes[[u] * len(mine)], boxes[mine], [r] * len(mine)
                        )
                        if mine[int(np.argmax(s))] in f:
                            ambiguous = True
                            break
                if not ambiguous:
                    break
            tot["whole_rows_lazy"] += len(whole)
    return {k: v / calls for k, v in tot.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[20, 100])
    args = ap.parse_args()
    print("per describe (learned), the peers' scenes, every target in turn:")
    for n in args.n:
        r = count(n)
        print(
            f"N={n}: {r['candidates']:.1f} target candidates in {r['rin_blocks']:.2f} RIN "
            f"blocks, {r['known_ambiguous']:.1f} known ambiguous without scores "
            f"({r['rin_blocks_pruned']:.2f} blocks without them); {r['distractors']:.2f} "
            f"distractors, {r['rpn_blocks']:.2f} RPN blocks of their rows, "
            f"{r['rpn_blocks_lazy']:.2f} the lazier way ({r['whole_rows_lazy']:.2f} whole rows "
            f"still needed); {r['tried']:.2f} candidates tried"
        )


if __name__ == "__main__":
    main()
