"""ROS 2 bags without ROS (the ``ros-bags`` extra, `rosbags`): the Detection2DArray messages
of a topic, read back for `refexp replay --bag`, and written (for tests and examples).

vision_msgs is registered from the message files shipped with refexp (the 4.x definitions),
so a bag recorded on a robot reads here with no ROS install.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ..errors import InputError, MissingExtraError

__all__ = ["detection_messages", "typestore", "write_detections"]

MESSAGES = Path(__file__).parent / "vision_msgs" / "msg"
DETECTIONS = "vision_msgs/msg/Detection2DArray"


def typestore() -> Any:
    """A rosbags type store with ROS 2 Kilted's messages and vision_msgs."""
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError as e:
        raise MissingExtraError("reading ROS 2 bags", "ros-bags") from e
    store = get_typestore(Stores.ROS2_KILTED)
    types: dict[str, Any] = {}
    for f in sorted(MESSAGES.glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(encoding="utf-8"), f"vision_msgs/msg/{f.stem}"))
    store.register(types)
    return store


def detection_messages(path: str | Path, topic: str) -> Iterator[tuple[int, Any]]:
    """(receive time in ns, message) of every Detection2DArray on ``topic``, in time order.

    Raises:
        InputError: the bag cannot be read, or has no such topic (the message names the
            topics it has).
    """
    from rosbags.highlevel import AnyReader

    store = typestore()
    try:
        reader = AnyReader([Path(path)], default_typestore=store)
        reader.open()
    except Exception as e:  # rosbags raises its own error types
        raise InputError(f"cannot read the bag {path}: {e}") from e
    try:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            have = ", ".join(sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections}))
            raise InputError(f"the bag {path} has no topic {topic}; it has: {have or 'none'}")
        for c in conns:
            if c.msgtype != DETECTIONS:
                raise InputError(f"topic {topic} holds {c.msgtype}, not {DETECTIONS}")
        for conn, t, raw in reader.messages(connections=conns):
            yield t, reader.deserialize(raw, conn.msgtype)
    finally:
        reader.close()


def write_detections(
    path: str | Path,
    frames: Sequence[tuple[Sequence[Sequence[float]], Sequence[str], Sequence[str]]],
    topic: str = "/detections",
    period_ns: int = 33_333_333,
) -> Path:
    """Writes a bag of Detection2DArray messages: each frame is (xyxy pixel boxes, class ids,
    detection ids), stamped ``period_ns`` apart."""
    from rosbags.rosbag2 import Writer

    store = typestore()
    m = store.types
    Header, Time = m["std_msgs/msg/Header"], m["builtin_interfaces/msg/Time"]
    out = Path(path)
    with Writer(out, version=9) as w:
        conn = w.add_connection(topic, DETECTIONS, typestore=store)
        for k, (boxes, labels, ids) in enumerate(frames):
            t = k * period_ns
            header = Header(stamp=Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000),
                            frame_id="camera")  # fmt: skip
            dets = [_detection(m, header, b, c, i) for b, c, i in zip(boxes, labels, ids)]
            msg = m[DETECTIONS](header=header, detections=dets)
            w.write(conn, t, store.serialize_cdr(msg, DETECTIONS))
    return out


def _detection(m: Any, header: Any, box: Sequence[float], class_id: str, det_id: str) -> Any:
    import numpy as np

    x0, y0, x1, y1 = (float(v) for v in box)
    v = "vision_msgs/msg/"
    pose = m["geometry_msgs/msg/PoseWithCovariance"](
        pose=m["geometry_msgs/msg/Pose"](
            position=m["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
            orientation=m["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        ),
        covariance=np.zeros(36, dtype=np.float64),
    )
    hyp = m[v + "ObjectHypothesisWithPose"](
        hypothesis=m[v + "ObjectHypothesis"](class_id=class_id, score=1.0), pose=pose
    )
    centre = m[v + "Pose2D"](position=m[v + "Point2D"](x=(x0 + x1) / 2, y=(y0 + y1) / 2), theta=0.0)
    bbox = m[v + "BoundingBox2D"](center=centre, size_x=x1 - x0, size_y=y1 - y0)
    return m[v + "Detection2D"](header=header, results=[hyp], bbox=bbox, id=det_id)
