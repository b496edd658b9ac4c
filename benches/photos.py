"""The words on the shared photos: every ambiguous object (one whose class has another member
in the photo), as the checked speaker says it in the image view and in the table view.

The objects come from the offline COCO detector (`refexp.detect.detect`, its defaults). The
table's rows are what the README shows, and a test checks that they are this script's.

    python benches/photos.py --photos ../shared/data/images \\
        --detector ../shared/models/centernet-mobilenetv3-coco80.onnx
"""

from __future__ import annotations

import argparse
from pathlib import Path

import refexp

PHOTOS = ("ambiguous_scene.jpg", "current_scene.jpg", "tabletop_many.jpg")


def rows(photos: Path, detector: Path) -> list[str]:
    """One Markdown row per ambiguous object: photo, object (index: label), and the words in
    the image view and the table view."""
    out = []
    for name in PHOTOS:
        d = refexp.detect.detect(str(photos / name), str(detector))
        keys = [refexp.label_key(v) for v in d.labels]
        scene = refexp.Scene(d)
        said = {v: scene.describe_all(view=v) for v in ("image", "table")}
        for i, key in enumerate(keys):
            if keys.count(key) < 2:
                continue
            image, table = said["image"][i], said["table"][i]
            mark = {True: "", False: " (unsure)"}
            out.append(
                f"| {name} | {i}: {d.labels[i]} | {image.text}{mark[image.unique]} "
                f"| {table.text}{mark[table.unique]} |"
            )
    return out


def table(photos: Path, detector: Path) -> str:
    head = ['| photo | object | view="image" | view="table" |', "|---|---|---|---|"]
    return "\n".join(head + rows(photos, detector)) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--photos", type=Path, default=Path("../shared/data/images"))
    p.add_argument(
        "--detector", type=Path, default=Path("../shared/models/centernet-mobilenetv3-coco80.onnx")
    )
    args = p.parse_args()
    print(table(args.photos, args.detector), end="")


if __name__ == "__main__":
    main()
