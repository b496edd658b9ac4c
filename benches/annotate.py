"""Annotating a dataset end to end: COCO JSON -> scene set -> Parquet, locally and on Ray.

A COCO-format instances file is generated: ``--images`` images (default 100,000) with 10
objects each from about 3 classes per image, so most objects are ambiguous. Each step runs
in a child process, timed, with its peak RSS (``wait4``):

* ``scenes``: ``refexp scenes --from coco`` (the streaming parser) to one JSONL file, and,
  for comparison, loading the same file with ``json.load``;
* ``annotate``: ``refexp annotate`` of that scene set to Parquet (the default checked
  method, ambiguous targets);
* ``end to end``: the two together, in scenes per second;
* ``annotate x10``: the same on a 10x larger scene set (the RSS must not grow);
* ``ray``: the same job on a local Ray instance with 1 and 2 workers. The instance is
  started first and its start-up reported apart, as a cluster is running before a job is
  sent to it; the job's time includes starting the workers and loading the model in each.

    python benches/annotate.py                       # 10^5 images, 10^6 for the RSS check
    python benches/annotate.py --images 20000 --no-ray --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

CLASSES = ["cup", "book", "bottle", "apple", "fork", "knife", "plate", "bowl", "mouse", "vase"]


def make_coco(path: Path, images: int, objects: int = 10, seed: int = 0) -> None:
    """A COCO instances file, written as a stream."""
    rng = random.Random(seed)
    with path.open("w", encoding="utf-8") as f:
        f.write('{"info": {"description": "refexp benchmark"}, "images": [')
        for i in range(images):
            sep = "," if i else ""
            f.write(f'{sep}{{"id": {i + 1}, "file_name": "{i + 1:012d}.jpg", ')
            f.write('"width": 640, "height": 480}')
        f.write('], "annotations": [')
        ann = 0
        for i in range(images):
            kinds = rng.sample(range(len(CLASSES)), 3)
            for _ in range(objects):
                w, h = rng.uniform(20, 160), rng.uniform(20, 160)
                x, y = rng.uniform(0, 640 - w), rng.uniform(0, 480 - h)
                ann += 1
                sep = "," if ann > 1 else ""
                f.write(
                    f'{sep}{{"id": {ann}, "image_id": {i + 1}, "category_id": '
                    f'{rng.choice(kinds) + 1}, "bbox": [{x:.1f}, {y:.1f}, {w:.1f}, {h:.1f}], '
                    f'"area": {w * h:.1f}, "iscrowd": 0}}'
                )
        f.write('], "categories": [')
        f.write(",".join(f'{{"id": {k + 1}, "name": "{c}"}}' for k, c in enumerate(CLASSES)))
        f.write("]}")


def repeat_scenes(src: Path, dst: Path, times: int) -> None:
    """A larger scene set: every scene again under new ids."""
    lines = src.read_text(encoding="utf-8").splitlines()
    with dst.open("w", encoding="utf-8") as f:
        f.writelines(line + "\n" for line in lines)
        for k in range(1, times):
            for line in lines:
                doc = json.loads(line)
                doc["id"] = f"{doc['id']}-{k}"
                f.write(json.dumps(doc, separators=(",", ":")) + "\n")


def measured(args: list[str], env: dict[str, str] | None = None) -> dict[str, float]:
    """Runs a command; its wall time and peak RSS (MB)."""
    t0 = time.perf_counter()
    p = subprocess.Popen(args, env={**os.environ, **(env or {})}, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(p.pid, 0)
    seconds = time.perf_counter() - t0
    if status != 0:
        raise SystemExit(f"failed ({status}): {' '.join(args)}")
    return {"seconds": seconds, "peak_rss_mb": usage.ru_maxrss / 1024}


def run(images: int, ray: bool, big: int) -> dict[str, Any]:
    cli = [sys.executable, "-m", "refexp"]
    out: dict[str, Any] = {"images": images, "machine": platform.processor() or platform.machine()}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        coco, scenes = d / "instances.json", d / "scenes.jsonl"
        make_coco(coco, images)
        out["coco_mb"] = coco.stat().st_size / 1e6
        out["json_load"] = measured(
            [sys.executable, "-c", f"import json; json.load(open({str(coco)!r}))"]
        )
        out["scenes"] = measured([*cli, "scenes", "--from", "coco", str(coco), "-o", str(scenes)])
        ann = [*cli, "annotate", str(scenes), "--no-progress"]
        out["annotate"] = measured([*ann, "-o", str(d / "a.parquet")])
        summary = json.loads((d / "a.parquet" / "_summary.json").read_text())
        out["rows"] = summary["rows"]
        for k in ("scenes", "annotate"):
            out[k]["scenes_per_s"] = images / out[k]["seconds"]
        total = out["scenes"]["seconds"] + out["annotate"]["seconds"]
        out["end_to_end"] = {"seconds": total, "scenes_per_s": images / total}
        if big > 1:
            bigger = d / "scenes-big.jsonl"
            repeat_scenes(scenes, bigger, big)
            big_run = measured([*cli, "annotate", str(bigger), "--no-progress", "-o",
                                str(d / "big.parquet")])  # fmt: skip
            big_run["scenes"] = images * big
            big_run["scenes_per_s"] = images * big / big_run["seconds"]
            out["annotate_big"] = big_run
        if ray:
            report = d / "ray.json"
            child = [sys.executable, __file__, "--ray-child", str(scenes), str(d), str(report)]
            usage = measured(child)
            times = json.loads(report.read_text())
            out["ray_init_seconds"] = times["init"]
            for workers in (1, 2):
                r = {"seconds": times[str(workers)], "peak_rss_mb": usage["peak_rss_mb"]}
                r["scenes_per_s"] = images / r["seconds"]
                r["vs_local"] = r["scenes_per_s"] / out["annotate"]["scenes_per_s"]
                r["rows_identical"] = _same(d / "a.parquet", d / f"ray{workers}.parquet")
                out[f"ray_{workers}"] = r
    return out


def ray_child(scenes: str, folder: str, report: str) -> None:
    """Starts a local Ray instance, then times the job with 1 and 2 workers."""
    import ray

    t0 = time.perf_counter()
    ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
    times: dict[str, float] = {"init": time.perf_counter() - t0}
    import refexp

    for workers in (1, 2):
        t0 = time.perf_counter()
        refexp.annotate(scenes, Path(folder) / f"ray{workers}.parquet", ray="local",
                        workers=workers)  # fmt: skip
        times[str(workers)] = time.perf_counter() - t0
    ray.shutdown()
    Path(report).write_text(json.dumps(times))


def _same(a: Path, b: Path) -> bool:
    import pyarrow.parquet as pq

    return bool(pq.read_table(a).equals(pq.read_table(b)))


def format_report(r: dict[str, Any]) -> str:
    n = r["images"]
    lines = [
        f"{n:,} COCO images x 10 objects ({r['coco_mb']:.0f} MB), {r['rows']:,} rows, "
        f"{os.cpu_count()} cores",
        "",
        "| step | seconds | scenes/s | peak RSS MB |",
        "|---|---|---|---|",
        f"| json.load of the COCO file (for comparison) | {r['json_load']['seconds']:.1f} | – | "
        f"{r['json_load']['peak_rss_mb']:.0f} |",
        f"| refexp scenes --from coco (streaming) | {r['scenes']['seconds']:.1f} | "
        f"{r['scenes']['scenes_per_s']:,.0f} | {r['scenes']['peak_rss_mb']:.0f} |",
        f"| refexp annotate to Parquet | {r['annotate']['seconds']:.1f} | "
        f"{r['annotate']['scenes_per_s']:,.0f} | {r['annotate']['peak_rss_mb']:.0f} |",
        f"| end to end, COCO JSON to Parquet | {r['end_to_end']['seconds']:.1f} | "
        f"{r['end_to_end']['scenes_per_s']:,.0f} | – |",
    ]
    if "annotate_big" in r:
        b = r["annotate_big"]
        lines.append(
            f"| refexp annotate, {b['scenes']:,} scenes | {b['seconds']:.1f} | "
            f"{b['scenes_per_s']:,.0f} | {b['peak_rss_mb']:.0f} |"
        )
    if "ray_init_seconds" in r:
        lines.append(
            f"| starting the local Ray instance (once) | {r['ray_init_seconds']:.1f} | – | – |"
        )
    for w in (1, 2):
        if f"ray_{w}" in r:
            x = r[f"ray_{w}"]
            lines.append(
                f"| annotate on Ray (local), {w} worker{'s' if w > 1 else ''} | "
                f"{x['seconds']:.1f} | {x['scenes_per_s']:,.0f} ({x['vs_local']:.2f}x local, "
                f"rows {'identical' if x['rows_identical'] else 'DIFFERENT'}) | "
                f"{x['peak_rss_mb']:.0f} (driver) |"
            )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--images", type=int, default=100_000)
    ap.add_argument("--big", type=int, default=10, help="the RSS check's size, x --images")
    ap.add_argument("--no-ray", action="store_true")
    ap.add_argument("--json", help="write the report here")
    ap.add_argument("--ray-child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.ray_child:
        ray_child(*args.ray_child)
        return
    report = run(args.images, not args.no_ray, args.big)
    print(format_report(report))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
