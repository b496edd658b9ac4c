"""The annotation rows' columns: their meaning, the Arrow schema, and the engine's column
buffers as Arrow record batches (Parquet) or as row dicts (JSON Lines, without pyarrow)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import MissingExtraError

__all__ = ["COLUMNS", "pyarrow", "record_batch", "rows", "schema"]

#: The output's columns, in order, and their meaning.
COLUMNS = {
    "scene_id": "the scene's id (string)",
    "image": "the picture's file name or URL, where the source gives it (string, or null)",
    "image_size": "the picture's (width, height), where the source gives it (2 x float32, or null)",
    "object": "index of the object in its scene (int32)",
    "object_id": "the source's id of the object (COCO annotation id, ...), or null (string)",
    "label": "its class, as its scene spells it, in display form (string)",
    "box": "its box as the scene gives it, in the scene's units and box_format (4 x float32)",
    "text": "the referring expression (string)",
    "form": "type, relation, relations or position (string)",
    "relations": "the relation keys said (list of strings)",
    "reference": "index of the (first) reference object, or null (int64)",
    "unique": "whether the method's check passed (bool)",
    "lead": "the soft listener's lead of the words, or null (float32)",
    "method": "checked, learned or krreg (string)",
    "model": "content hash of the speaking model (string)",
}


def pyarrow() -> Any:
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError as e:
        raise MissingExtraError("annotating a dataset to Parquet", "annotate") from e
    return pyarrow


def schema() -> Any:
    pa = pyarrow()
    return pa.schema(
        [
            ("scene_id", pa.string()),
            ("image", pa.string()),
            ("image_size", pa.list_(pa.float32(), 2)),
            ("object", pa.int32()),
            ("object_id", pa.string()),
            ("label", pa.string()),
            ("box", pa.list_(pa.float32(), 4)),
            ("text", pa.string()),
            ("form", pa.string()),
            ("relations", pa.list_(pa.string())),
            ("reference", pa.int64()),
            ("unique", pa.bool_()),
            ("lead", pa.float32()),
            ("method", pa.string()),
            ("model", pa.string()),
        ]
    )


def _strings(column: tuple[bytes, Any, Any]) -> list[str | None]:
    data, offsets, valid = column
    bounds = offsets.tolist()
    out: list[str | None] = [data[a:b].decode("utf-8") for a, b in zip(bounds, bounds[1:])]
    if valid is not None:
        out = [v if ok else None for v, ok in zip(out, valid.tolist())]
    return out


def rows(c: dict[str, Any], model_hash: str) -> list[dict[str, Any]]:
    """The engine's column buffers as row dicts (JSONL output, without pyarrow)."""
    keys = ("scene_id", "image", "object_id", "label", "text", "form")
    ids, images, oids, labels, texts, forms = (_strings(c[k]) for k in keys)
    values, bounds = _strings(c["relation_values"]), c["relation_offsets"].tolist()
    out = []
    for k in range(c["rows"]):
        ref, lead = int(c["reference"][k]), float(c["lead"][k])
        size = [float(v) for v in c["image_size"][k]] if c["image_size_valid"][k] else None
        out.append(
            {
                "scene_id": ids[k],
                "image": images[k],
                "image_size": size,
                "object": int(c["object"][k]),
                "object_id": oids[k],
                "label": labels[k],
                "box": [float(v) for v in c["box"][k]],
                "text": texts[k],
                "form": forms[k],
                "relations": values[bounds[k] : bounds[k + 1]],
                "reference": None if ref < 0 else ref,
                "unique": bool(c["unique"][k]),
                "lead": None if lead != lead else lead,
                "method": c["method"],
                "model": model_hash,
            }
        )
    return out


def record_batch(c: dict[str, Any], model_hash: str) -> Any:
    """The engine's column buffers as an Arrow record batch (no copy of the strings)."""
    pa = pyarrow()
    n = c["rows"]

    def strings(key: str) -> Any:
        data, offsets, valid = c[key]
        # The validity bitmap: bit k set when row k is not null (None: nothing is null).
        bitmap = None if valid is None else pa.array(valid, pa.bool_()).buffers()[1]
        return pa.StringArray.from_buffers(
            len(offsets) - 1, pa.py_buffer(offsets), pa.py_buffer(data), bitmap
        )

    reference, lead = c["reference"], c["lead"]
    size_valid = c["image_size_valid"]
    sizes = pa.FixedSizeListArray.from_arrays(
        pa.array(c["image_size"].reshape(-1), pa.float32()), 2
    )
    if not size_valid.all():
        sizes = pa.array(
            [list(v) if ok else None for v, ok in zip(c["image_size"].tolist(), size_valid)],
            pa.list_(pa.float32(), 2),
        )
    arrays = [
        strings("scene_id"),
        strings("image"),
        sizes,
        pa.array(c["object"], pa.int32()),
        strings("object_id"),
        strings("label"),
        pa.FixedSizeListArray.from_arrays(pa.array(c["box"].reshape(-1), pa.float32()), 4),
        strings("text"),
        strings("form"),
        pa.ListArray.from_arrays(
            pa.array(c["relation_offsets"], pa.int32()), strings("relation_values")
        ),
        pa.array(reference, pa.int64(), mask=reference < 0),
        pa.array(c["unique"], pa.bool_()),
        pa.array(lead, pa.float32(), mask=np.isnan(lead)),
        pa.array([c["method"]] * n, pa.string()),
        pa.array([model_hash] * n, pa.string()),
    ]
    return pa.RecordBatch.from_arrays(arrays, schema=schema())
