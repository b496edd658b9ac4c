"""Instructions per call from Python, counted by valgrind's callgrind (deterministic, so two
engines compare on a noisy machine without interleaving).

    python benches/instructions.py                 # describe and Scene.describe, N = 20
    python benches/instructions.py --n 100 --calls 1000
    python benches/instructions.py --targets nothing-passes --n 100 --calls 100
    python benches/instructions.py --targets cycle --method learned --calls 1000

The calls describe targets of the 20 scenes of ``benches/peers.py`` at size N with the
checked speaker (``--method learned`` for the paper's method), chosen by what the checked
speaker says (``--targets``):

* ``position`` (the default): a position heard and passed in 3 words ("the left cup"), the
  common path that sets its median;
* ``longer-position``: a position in more words ("the second cup from the top");
* ``relation``: one relation that passes ("the cup to the left of the bowl");
* ``next-to``: "next to" that passes;
* ``nothing-passes``: targets for which nothing passes (``unique`` is False), the tail;
* ``cycle``: no choice, call k describes target k mod N of scene k mod 20, as
  ``benches/calls.py`` does (the figures of the fifth round in ``docs/performance.md``).

Each count is the difference between a run of ``--calls`` calls and a run of none, divided
by ``--calls``, read from the program's main (what the interpreter does before and after
``main`` is left out). String hashing is fixed (``PYTHONHASHSEED=0``) and numpy's threads
are one, so the counts repeat. Needs ``valgrind`` and ``callgrind_annotate`` on the PATH.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

MODES = ("describe", "Scene.describe")

TARGETS = ("position", "longer-position", "relation", "next-to", "nothing-passes", "cycle")


def chosen(e: Any, targets: str) -> bool:
    """Whether the expression `e` is of the kind `targets` names."""
    words = len(e.text.split())
    return {
        "position": e.form == "position" and words == 3,
        "longer-position": e.form == "position" and words > 3 and e.unique,
        "relation": e.form == "relation" and e.unique,
        "next-to": e.form == "next_to" and e.unique,
        "nothing-passes": not e.unique,
    }[targets]


def loop(n: int, calls: int, mode: str, targets: str, method: str) -> None:
    """The calls themselves (run under valgrind)."""
    sys.path.insert(0, str(Path(__file__).parent))
    import warnings

    from peers import scene

    import refexp

    warnings.simplefilter("ignore")  # the learned method's warning on the bundled model
    refexp.set_parallel(False)
    scenes = [scene(n, s) for s in range(20)]
    if targets == "cycle":
        jobs = [(k % 20, *scenes[k % 20], k % n) for k in range(20 * n)]
    else:
        jobs = [
            (s, b, labels, t)
            for s, (b, labels) in enumerate(scenes)
            for t in range(n)
            if chosen(refexp.describe(b, labels, t), targets)
        ]
    if not jobs:
        raise SystemExit(f"no target of the kind {targets!r} at N = {n}")
    prepared = [refexp.Scene(b, labels) for b, labels in scenes]
    kw = {} if method == "checked" else {"method": method}
    for k in range(calls):
        s, b, labels, t = jobs[k % len(jobs)]
        if mode == "describe":
            refexp.describe(b, labels, t, **kw)
        else:
            prepared[s].describe(t, **kw)


def counted(n: int, calls: int, mode: str, targets: str, method: str) -> int:
    """Instructions of the program's main for `calls` calls."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable,
             __file__, "--loop", mode, "--n", str(n), "--calls", str(calls),
             "--targets", targets, "--method", method],
            check=True, capture_output=True,
            env={**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"},
        )  # fmt: skip
        text = subprocess.run(
            ["callgrind_annotate", "--inclusive=yes", str(out)],
            check=True, capture_output=True, text=True,
        ).stdout  # fmt: skip
    main = [
        int(m.group(1).replace(",", ""))
        for m in re.finditer(r"^\s*([\d,]+) \([^)]*\)\s+\S*\(below main\)", text, re.M)
    ]
    if not main:
        raise SystemExit("callgrind_annotate printed no '(below main)' line")
    return max(main)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20, help="objects per scene")
    ap.add_argument("--calls", type=int, default=3000)
    ap.add_argument("--targets", choices=TARGETS, default="position",
                    help="which targets are described (see above)")  # fmt: skip
    ap.add_argument("--method", choices=("checked", "learned"), default="checked")
    ap.add_argument("--loop", choices=MODES, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.loop:
        loop(a.n, a.calls, a.loop, a.targets, a.method)
        return
    for mode in MODES:
        counts = [counted(a.n, calls, mode, a.targets, a.method) for calls in (a.calls, 0)]
        per_call = (counts[0] - counts[1]) / a.calls
        print(f"{mode} N={a.n} {a.method} {a.targets}: {per_call / 1e3:.1f}k instructions "
              "per call", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
