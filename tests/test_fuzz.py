"""Short fuzz runs of the file formats (atheris): the weights loader and the scene-file reader.

Each run feeds 60,000 inputs (120,000 in all) derived from valid files; the harnesses in
`fuzz/` fail on anything but success or a `RefexpError`. `RUST_BACKTRACE=1` is set, and no Rust
panic message may appear. Longer runs: `python fuzz/fuzz_weights.py -atheris_runs=10000000`.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import need_module

ROOT = Path(__file__).resolve().parents[1]
RUNS = 60_000


@pytest.mark.parametrize("harness", ["fuzz_weights.py", "fuzz_scene.py"])
def test_fuzz_harness_finds_nothing(harness: str, tmp_path: Path) -> None:
    need_module("atheris")
    env = dict(os.environ, RUST_BACKTRACE="1")
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "fuzz" / harness),
            f"-atheris_runs={RUNS}",
            "-seed=1",
            f"-artifact_prefix={tmp_path}/",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    out = done.stdout + done.stderr
    assert done.returncode == 0, out[-4000:]
    assert f"Done {RUNS}" in out
    assert "panicked" not in out and "PanicException" not in out
