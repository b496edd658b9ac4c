"""The `refexp` command line, run as a user would (a subprocess)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import refexp

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "examples" / "ambiguous_scene.json"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "refexp", *args], capture_output=True, text=True, timeout=120
    )


@pytest.fixture(scope="module")
def model_file(toy_model: refexp.Model, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return toy_model.save(tmp_path_factory.mktemp("m") / "toy.safetensors")


def test_describe_prints_the_sentence(model_file: Path, toy_model: refexp.Model) -> None:
    r = run("describe", str(SCENE), "--target", "2", "--model", str(model_file))
    assert r.returncode == 0, r.stderr
    scene = json.loads(SCENE.read_text())
    boxes = [o["box"] for o in scene["objects"]]
    labels = [o["label"] for o in scene["objects"]]
    want = refexp.describe(boxes, labels, 2, image_size=(640, 576), model=toy_model)
    assert r.stdout.strip() == want.text


def test_describe_json_and_all(model_file: Path) -> None:
    r = run("describe", str(SCENE), "-t", "1", "--json", "--model", str(model_file))
    d = json.loads(r.stdout)
    assert d["target"] == 1 and d["target_label"] == "banana" and d["method"] == "checked"
    assert d["form"] in ("relation", "relations", "position") and d["lead"] is not None
    r = run(
        "describe", str(SCENE), "--all", "--json", "--method", "krreg", "--model", str(model_file)
    )
    lst = json.loads(r.stdout)
    assert [e["target"] for e in lst] == list(range(6)) and {e["method"] for e in lst} == {"krreg"}


def test_errors_are_one_line_with_exit_2(model_file: Path, tmp_path: Path) -> None:
    r = run("describe", str(SCENE), "--target", "9", "--model", str(model_file))
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "out of range" in r.stderr
    bad = tmp_path / "bad.json"
    bad.write_text('{"objects": [{"label": "cup", "box": [1, 2, 3]}]}')
    r = run("describe", str(bad), "--target", "0", "--model", str(model_file))
    assert r.returncode == 2 and "objects[0].box" in r.stderr
    bad.write_text("{not json")
    r = run("describe", str(bad), "--target", "0", "--model", str(model_file))
    assert r.returncode == 2 and "not valid JSON" in r.stderr
    r = run("describe", str(SCENE), "--target", "0", "--model", str(tmp_path / "none"))
    assert r.returncode == 2 and "does not exist" in r.stderr


def test_help_has_examples() -> None:
    for sub in ("describe", "draw", "detect", "eval", "train", "evaluate-model", "convert-keras"):
        r = run(sub, "--help")
        assert r.returncode == 0 and "example" in r.stdout


def test_convert_keras_cli(keras_paths: tuple[Path, Path], tmp_path: Path) -> None:
    out = tmp_path / "dogan.safetensors"
    r = run("convert-keras", str(keras_paths[0]), str(keras_paths[1]), "-o", str(out))
    assert r.returncode == 0, r.stderr
    r = run("describe", str(SCENE), "--target", "2", "--model", str(out))
    assert r.returncode == 0 and r.stdout.startswith("the ") and "banana" in r.stdout


def test_scene_file_schema_errors(tmp_path: Path) -> None:
    from refexp.data.scene_file import parse_scene

    for doc, msg in (
        ([], "top level"),
        ({"objects": []}, "non-empty"),
        ({"objects": [{"label": "a", "box": [0, 0, 1, 1]}], "imagesize": [1, 1]}, "unknown keys"),
        ({"objects": [{"label": "a", "box": [0, 0, 1, 1]}], "image_size": [1]}, "image_size"),
        ({"objects": [{"label": "a", "box": [0, 0, 1, 1]}], "box_format": "yx"}, "box_format"),
        ({"objects": [{"label": "", "box": [0, 0, 1, 1]}]}, "label"),
        ({"objects": [{"label": "a", "box": [0, 0, True, 1]}]}, "box"),
        ({"objects": ["cup"]}, "objects"),
    ):
        with pytest.raises(refexp.SceneFileError, match=msg):
            parse_scene(doc)
    s = parse_scene({"objects": [{"label": "a", "box": [0, 0, 1, 1], "_score": 0.9}]})
    assert s.labels == ["a"] and s.box_format == "xyxy" and s.image_size is None
