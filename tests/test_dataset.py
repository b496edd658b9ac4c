"""Annotating datasets: scene sets from each source, refexp annotate locally and on Ray."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

import refexp
from refexp.cli import main
from refexp.data.annotate import COLUMNS, plan_chunks
from refexp.data.scene_file import parse_scene_text
from refexp.data.sources import iter_lines, iter_scenes, write_scenes

from conftest import need_module, need_shared

REPO = Path(__file__).resolve().parents[1]


def coco_file(path: Path) -> Path:
    """A small COCO file: three images (one with no annotation), a crowd annotation,
    segmentation polygons and fields refexp does not read."""
    doc = {
        "info": {"year": 2017},
        "images": [
            {"id": 1, "file_name": "a.jpg", "width": 640, "height": 480, "license": 3},
            {"id": 2, "file_name": "b.jpg", "width": 320, "height": 240},
            {"id": 3, "file_name": "c.jpg", "width": 100, "height": 100},
        ],
        "annotations": [
            {"id": 10, "image_id": 1, "category_id": 47, "bbox": [10, 20, 50, 60],
             "segmentation": [[1, 2, 3, 4, 5, 6]], "area": 3000, "iscrowd": 0},
            {"id": 11, "image_id": 1, "category_id": 47, "bbox": [400, 20, 50, 60], "iscrowd": 0},
            {"id": 12, "image_id": 1, "category_id": 73, "bbox": [200, 100, 150, 120]},
            {"id": 13, "image_id": 1, "category_id": 1, "bbox": [0, 0, 640, 480], "iscrowd": 1},
            {"id": 14, "image_id": 2, "category_id": 73, "bbox": [5, 5, 100, 100], "iscrowd": 0},
        ],
        "categories": [
            {"id": 1, "name": "person"},
            {"id": 47, "name": "cup"},
            {"id": 73, "name": "laptop"},
        ],
    }  # fmt: skip
    path.write_text(json.dumps(doc))
    return path


def test_coco_scenes(tmp_path: Path) -> None:
    scenes = list(iter_scenes(coco_file(tmp_path / "c.json"), "coco"))
    assert [s["id"] for s in scenes] == ["1", "2"]  # image 3 has no annotation
    first = scenes[0]
    assert first["image"] == "a.jpg" and first["image_size"] == [640, 480]
    assert first["box_format"] == "xywh"
    assert [o["label"] for o in first["objects"]] == ["cup", "cup", "laptop"]  # no crowd
    assert first["objects"][0]["box"] == [10, 20, 50, 60]
    # Every line is a valid scene file.
    for line in iter_lines(tmp_path / "c.json", "coco"):
        assert parse_scene_text(line).labels
    bad = tmp_path / "bad.json"
    bad.write_text('{"images": [], "annotations": {}}')
    with pytest.raises(refexp.InputError, match="not a COCO instances file"):
        list(iter_lines(bad, "coco"))


def test_folder_and_openimages_scenes(tmp_path: Path) -> None:
    folder = tmp_path / "scenes"
    folder.mkdir()
    shutil.copy(REPO / "examples/ambiguous_scene.json", folder / "table.json")
    (folder / "b.json").write_text(
        json.dumps({"id": "given", "objects": [{"label": "cup", "box": [0.1, 0.1, 0.2, 0.2]}]})
    )
    docs = list(iter_scenes(folder, "folder"))
    assert [d["id"] for d in docs] == ["given", "table"]
    assert docs[1]["image_size"] == [640.0, 576.0] and len(docs[1]["objects"]) == 6
    csv = tmp_path / "boxes.csv"
    csv.write_text(
        "ImageID,Source,LabelName,Confidence,XMin,XMax,YMin,YMax\n"
        "a,x,/m/cup,1,0.1,0.2,0.1,0.3\n"
        "a,x,/m/cup,1,0.5,0.6,0.1,0.3\n"
        "b,x,/m/dog,1,0.0,0.5,0.0,0.5\n"
    )
    names = tmp_path / "classes.csv"
    names.write_text("/m/cup,Cup\n/m/dog,Dog\n")
    oi = list(iter_scenes(csv, "openimages", classes=names))
    assert [d["id"] for d in oi] == ["a", "b"]
    assert [o["label"] for o in oi[0]["objects"]] == ["Cup", "Cup"]
    assert oi[1]["objects"][0]["label"] == "Dog"
    assert oi[0]["objects"][1]["box"] == pytest.approx([0.5, 0.1, 0.1, 0.2])
    # Without class names the labels are the MIDs, as documented.
    assert list(iter_scenes(csv, "openimages"))[1]["objects"][0]["label"] == "/m/dog"
    csv.write_text(csv.read_text() + "a,x,/m/cup,1,0.7,0.8,0.1,0.3\n")
    with pytest.raises(refexp.InputError, match="sort the file"):
        list(iter_scenes(csv, "openimages"))


def test_vrd_and_25vrd_scenes(tmp_path: Path) -> None:
    vrd = need_shared("data", "vrd")
    d25 = need_shared("data", "25vrd")
    out = write_scenes(iter_lines(vrd, "vrd", split="test"), tmp_path / "vrd.jsonl")
    assert out["scenes"] > 900
    first = json.loads((tmp_path / "vrd.jsonl").read_text().splitlines()[0])
    assert first["id"].endswith(".jpg") and first["image_size"][0] > 1
    shards = write_scenes(iter_lines(d25, "25vrd", split="test"), tmp_path / "d25", shard_size=200)
    assert len(shards["files"]) == -(-shards["scenes"] // 200) > 1
    s = refexp.annotate(tmp_path / "d25", tmp_path / "d25.jsonl", targets="all")
    assert s.scenes == shards["scenes"] and s.errors == 0 and s.rows > s.scenes


def annotated_rows(out: Path) -> list[dict[str, Any]]:
    if out.suffix == ".parquet":
        import pyarrow.parquet as pq

        return list(pq.read_table(out).to_pylist())
    return [json.loads(line) for f in sorted(out.glob("part-*.jsonl")) for line in f.open()]


def scene_set(tmp_path: Path) -> Path:
    """The COCO scenes, the example scene (with an id), and two bad lines."""
    path = tmp_path / "set.jsonl"
    example = json.loads((REPO / "examples/ambiguous_scene.json").read_text())
    example["id"] = "table"
    lines = list(iter_lines(coco_file(tmp_path / "c.json"), "coco"))
    lines += [
        "{not json",
        json.dumps(example),
        json.dumps({"objects": [{"label": "cup", "box": [0.1, 0.1, 0.2, 0.2]}]}),  # no id
        "",
        json.dumps({"id": "nan", "objects": [{"label": "cup", "box": [0.1, 0.1, 2.0, 0.2]}]}),
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("suffix", [".jsonl", ".parquet"])
def test_annotate_rows_are_describes(tmp_path: Path, suffix: str) -> None:
    if suffix == ".parquet":
        need_module("pyarrow")
    src = scene_set(tmp_path)
    out = tmp_path / f"out{suffix}"
    s = refexp.annotate(src, out, chunk_size=2)
    rows = annotated_rows(out)
    assert list(rows[0]) == list(COLUMNS)
    assert (s.scenes, s.errors, s.rows) == (6, 3, len(rows))  # blank lines do not count
    errors = [json.loads(line) for line in (out / "_errors.jsonl").open()]
    assert [e["line"] for e in errors] == [3, 5, 7]
    assert "not valid JSON" in errors[0]["error"] and "no 'id'" in errors[1]["error"]
    assert "outside" in errors[2]["error"]
    # Every row is what describe says for that object of that scene.
    scenes = {}
    for line in src.read_text().splitlines():
        try:
            sc = parse_scene_text(line)
        except refexp.SceneFileError:
            continue
        if sc.id:
            scenes[sc.id] = sc
    assert {r["scene_id"] for r in rows} == {"1", "table"}  # image 2 has one object
    model = refexp.Model.default()
    for r in rows:
        sc = scenes[r["scene_id"]]
        e = refexp.describe(sc.boxes, sc.labels, r["object"], **sc.kwargs())
        assert (r["text"], r["form"], r["unique"]) == (e.text, e.form, e.unique)
        assert tuple(r["relations"]) == e.relations and r["reference"] == e.reference
        assert r["box"] == pytest.approx(sc.boxes[r["object"]])
        assert r["model"] == model.content_hash and r["method"] == "checked"
    # The example's two bananas are its only ambiguous objects.
    assert sorted(r["object"] for r in rows if r["scene_id"] == "table") == [1, 2]
    every = refexp.annotate(src, tmp_path / f"all{suffix}", targets="all")
    assert every.rows == 3 + 1 + 6


def test_resume_skips_written_chunks_and_gives_the_same_files(tmp_path: Path) -> None:
    src = scene_set(tmp_path)
    out = tmp_path / "out.jsonl"
    first = refexp.annotate(src, out, chunk_size=2)
    before = {p.name: p.read_bytes() for p in out.glob("part-*")}
    assert first.chunks == len(plan_chunks(src, 2)) == 4  # 7 lines
    (out / "part-00002.jsonl").unlink()
    again = refexp.annotate(src, out, chunk_size=2, resume=True)
    assert (again.chunks, again.skipped_chunks) == (1, 3)
    assert (again.scenes, again.rows, again.errors) == (first.scenes, first.rows, first.errors)
    assert {p.name: p.read_bytes() for p in out.glob("part-*")} == before
    assert json.loads((out / "_summary.json").read_text())["rows"] == first.rows


def test_annotate_errors(tmp_path: Path) -> None:
    src = scene_set(tmp_path)
    with pytest.raises(refexp.InputError, match=r"\.parquet or \.jsonl"):
        refexp.annotate(src, tmp_path / "out")
    with pytest.raises(refexp.InputError, match="targets"):
        refexp.annotate(src, tmp_path / "o.jsonl", targets="some")
    with pytest.raises(refexp.InputError, match="method"):
        refexp.annotate(src, tmp_path / "o.jsonl", method="best")
    with pytest.raises(refexp.InputError, match="does not exist"):
        refexp.annotate(tmp_path / "missing.jsonl", tmp_path / "o.jsonl")
    (tmp_path / "file.jsonl").write_text("")
    with pytest.raises(refexp.InputError, match="is a file"):
        refexp.annotate(src, tmp_path / "file.jsonl")


def test_cli_scenes_and_annotate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenes = tmp_path / "s.jsonl"
    assert main(["scenes", "--from", "coco", str(coco_file(tmp_path / "c.json")),
                 "-o", str(scenes)]) == 0  # fmt: skip
    assert len(scenes.read_text().splitlines()) == 2
    out = tmp_path / "a.jsonl"
    assert main(["annotate", str(scenes), "-o", str(out), "--no-progress"]) == 0
    assert "2 scenes, 2 rows, 0 bad scenes" in capsys.readouterr().err
    assert main(["annotate", str(scenes), "-o", str(tmp_path / "x")]) == 2


def test_ray_rows_match_the_local_run(tmp_path: Path) -> None:
    need_module("ray")
    need_module("pyarrow")
    import ray

    src = scene_set(tmp_path)
    local = refexp.annotate(src, tmp_path / "local.parquet", chunk_size=2)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        for workers in (1, 2):
            out = tmp_path / f"ray{workers}.parquet"
            s = refexp.annotate(src, out, chunk_size=2, ray="local", workers=workers)
            assert (s.scenes, s.rows, s.errors) == (local.scenes, local.rows, local.errors)
            assert annotated_rows(out) == annotated_rows(tmp_path / "local.parquet")
            assert (out / "_errors.jsonl").read_text() == (
                tmp_path / "local.parquet" / "_errors.jsonl"
            ).read_text()
    finally:
        ray.shutdown()
