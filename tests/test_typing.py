"""The compiled module's stub matches it, and the package type-checks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import need_module

need_module("mypy")
REPO = Path(__file__).resolve().parents[1]


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", *args], capture_output=True, text=True, cwd=REPO, timeout=300
    )


def test_stub_matches_the_compiled_module() -> None:
    r = run("mypy.stubtest", "refexp._refexp")
    assert r.returncode == 0, r.stdout + r.stderr


def test_package_type_checks() -> None:
    r = run("mypy", "python/refexp")
    assert r.returncode == 0, r.stdout + r.stderr
