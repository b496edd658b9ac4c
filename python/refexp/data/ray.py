"""Annotating on Ray: Ray Data runs the local run's chunks,
``from_items(chunks).map_batches(ChunkAnnotator, concurrency=workers)``, one actor per worker
with the model loaded once; each worker writes its chunks' files exactly as the local run
does. Needs the ``scale`` extra.

Reaching the cluster: ``"local"`` starts a new local instance (never a session recorded on
the machine by an earlier run); an address or ``"auto"`` must answer within ``timeout``
seconds, else an `InputError` says so (Ray itself would retry forever)."""

from __future__ import annotations

import json
import socket
import threading
from dataclasses import asdict
from pathlib import Path
from typing import Any

from .. import _refexp
from ..errors import InputError, MissingExtraError
from ..model import Model
from .chunks import Chunk, Job, read_chunk

__all__ = ["ChunkAnnotator", "connect", "run"]

#: Seconds to reach a Ray cluster, by default.
DEFAULT_TIMEOUT = 60.0


class ChunkAnnotator:
    """A Ray worker: loads the model once, then annotates and writes whole chunks."""

    def __init__(self, model_bytes: bytes, out: str, options: Any, targets: str) -> None:
        # One core per worker: Ray spreads the workers.
        _refexp.set_parallel(False)
        self.job = Job(Model.from_bytes(model_bytes), Path(out), options, targets)

    def __call__(self, batch: dict[str, Any]) -> dict[str, Any]:
        metas = []
        for k in range(len(batch["index"])):
            chunk = Chunk(
                int(batch["index"][k]),
                str(batch["file"][k]),
                int(batch["offset"][k]),
                int(batch["first_line"][k]),
                int(batch["count"][k]),
            )
            metas.append(
                json.dumps(self.job.write(chunk, self.job.describe(chunk, *read_chunk(chunk))))
            )
        return {"meta": metas}


def _probe(address: str, timeout: float) -> None:
    """A ``host:port`` address must accept a connection within ``timeout``."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except OSError as e:
        raise InputError(
            f"cannot reach the Ray cluster at {address!r} within {timeout:g} s: {e}"
        ) from None


def connect(address: str, timeout: float = DEFAULT_TIMEOUT, **init: Any) -> Any:
    """``ray`` with a connection to ``address`` (see the module docs)."""
    try:
        import ray
        import ray.data
    except ImportError as e:
        raise MissingExtraError("annotating on Ray", "scale") from e
    if ray.is_initialized():
        return ray
    if not (timeout > 0):
        raise InputError(f"ray_timeout must be a positive number of seconds, got {timeout!r}")
    if address != "local":
        _probe(address, timeout)
    failure: list[BaseException] = []

    def start() -> None:
        try:
            ray.init(address=address, log_to_driver=False, **init)
        except BaseException as e:  # reported by the caller's thread
            failure.append(e)

    t = threading.Thread(target=start, name="refexp-ray-init", daemon=True)
    t.start()
    t.join(timeout)
    if t.is_alive():
        raise InputError(f"cannot reach the Ray cluster at {address!r} within {timeout:g} s")
    if failure:
        raise InputError(f"cannot start Ray at {address!r}: {failure[0]}") from None
    return ray


def run(job: Any, todo: list[Any], address: str, workers: int | None, bar: Any,
        timeout: float = DEFAULT_TIMEOUT) -> list[dict[str, Any]]:  # fmt: skip
    """Annotates the chunks ``todo`` on Ray; the chunks' metadata."""
    ray = connect(address, timeout)
    if not todo:
        return []
    n = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    ds = ray.data.from_items([asdict(c) for c in todo])
    done = ds.map_batches(
        ChunkAnnotator,
        fn_constructor_kwargs={
            "model_bytes": job.model.to_bytes(),
            "out": str(job.out.resolve()),
            "options": job.options,
            "targets": job.targets,
        },
        batch_size=1,
        concurrency=min(n, len(todo)),
        num_cpus=1,
    )
    metas = []
    for row in done.iter_rows():
        meta = json.loads(row["meta"])
        metas.append(meta)
        if bar is not None:
            bar.update(meta["chunk"]["count"])
    return metas
