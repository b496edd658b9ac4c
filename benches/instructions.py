"""Instructions per call from Python, counted by valgrind's callgrind (deterministic, so two
engines compare on a noisy machine without interleaving).

    python benches/instructions.py                 # describe and Scene.describe, N = 20
    python benches/instructions.py --n 100 --calls 1000

The calls are those of the checked speaker's common path, which sets its median: targets it
says by a position heard and passed ("the left cup"; 3 words), over the 20 scenes of
``benches/peers.py`` at size N. Each count is the difference between a run of ``--calls``
calls and a run of none, divided by ``--calls``, read from the program's main (what the
interpreter does before and after ``main`` is left out). Needs ``valgrind`` and
``callgrind_annotate`` on the PATH.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

MODES = ("describe", "Scene.describe")


def loop(n: int, calls: int, mode: str) -> None:
    """The calls themselves (run under valgrind)."""
    sys.path.insert(0, str(Path(__file__).parent))
    from peers import scene

    import refexp

    refexp.set_parallel(False)
    scenes = [scene(n, s) for s in range(20)]
    jobs = [
        (s, b, labels, t)
        for s, (b, labels) in enumerate(scenes)
        for t in range(n)
        if (e := refexp.describe(b, labels, t)).form == "position" and len(e.text.split()) == 3
    ]
    prepared = [refexp.Scene(b, labels) for b, labels in scenes]
    for k in range(calls):
        s, b, labels, t = jobs[k % len(jobs)]
        if mode == "describe":
            refexp.describe(b, labels, t)
        else:
            prepared[s].describe(t)


def counted(n: int, calls: int, mode: str) -> int:
    """Instructions of the program's main for `calls` calls."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable,
             __file__, "--loop", mode, "--n", str(n), "--calls", str(calls)],
            check=True, capture_output=True,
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
    ap.add_argument("--loop", choices=MODES, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.loop:
        loop(a.n, a.calls, a.loop)
        return
    for mode in MODES:
        per_call = (counted(a.n, a.calls, mode) - counted(a.n, 0, mode)) / a.calls
        print(f"{mode} N={a.n}: {per_call / 1e3:.1f}k instructions per call", flush=True)


if __name__ == "__main__":
    main()
