"""The README and the docs say what the code does: their examples run and print what they
say, and their commands do not do what a user would not expect."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import refexp

REPO = Path(__file__).resolve().parents[1]


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.S)


def test_the_readme_tour_runs_and_prints_what_its_comments_say() -> None:
    (tour,) = python_blocks(REPO / "README.md")
    r = subprocess.run([sys.executable, "-c", tour], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    printed = r.stdout.splitlines()
    # Every `print(...)  # words` line of the tour prints its words (in order).
    expected = [
        line.split("#", 1)[1].strip()
        for line in tour.splitlines()
        if line.startswith("print(") and "#" in line
    ]
    assert len(expected) >= 4
    said = iter(printed)
    for want in expected:
        assert any(want in got for got in said), (want, printed)


def test_the_first_command_prints_what_the_readme_says() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "refexp", "describe", "examples/ambiguous_scene.json",
         "--target", "2"],
        capture_output=True, text=True, timeout=120, cwd=REPO,
    )  # fmt: skip
    assert r.stdout.strip() == "the right banana"
    assert "prints `the right banana`" in (REPO / "README.md").read_text()


def test_no_documented_command_writes_into_the_package() -> None:
    docs = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    for path in docs:
        for out in re.findall(r"--out\s+(\S+)", path.read_text()):
            assert not out.startswith("python/refexp"), (path.name, out)


def test_a_detections_scene_file_is_read_back() -> None:
    from refexp.data.scene_file import parse_scene
    from refexp.detect import Detections

    d = Detections([[1, 2, 30, 40], [50, 60, 70, 80]], ["cup", "book"], [0.9, 0.5], (100, 100))
    scene = parse_scene(d.to_dict())
    assert scene.labels == ["cup", "book"] and scene.image_size == (100.0, 100.0)
    assert refexp.describe(scene.boxes, scene.labels, 0, **scene.kwargs()).found


def test_the_documented_working_memory_is_the_measured_one() -> None:
    # The figure is checked by the core's test `working_memory_grows_by_400_bytes_per_object`.
    assert "400 bytes per object" in (REPO / "docs" / "performance.md").read_text()
    core = (REPO / "rust/refexp/src/nets/kernel/tests.rs").read_text()
    assert "assert_eq!((large - small) / 32, 400);" in core


def test_describe_all_is_parallel_only_where_the_docs_say() -> None:
    text = " ".join((REPO / "docs" / "performance.md").read_text().split())
    assert "So does `describe_all` with the learned method on scenes of 32 or more objects" in text
    learned = (REPO / "rust/refexp/src/speak/learned.rs").read_text()
    checked = "".join(f.read_text() for f in (REPO / "rust/refexp/src/speak/checked").glob("*.rs"))
    assert "parallel::enabled() && n >= 32" in learned and "parallel" not in checked
