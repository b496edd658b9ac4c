"""The ROS 2 node: refexp on a robot's topics (`refexp ros`, `python -m refexp.ros`).

Subscribes to detections (`vision_msgs/Detection2DArray`), the camera's `CameraInfo` (for the
image size), optionally a depth image, the `target` (`std_msgs/String`: a detection id, or a
class name with an index, "cup 1", counted from the left from 0) and `heard` (what a person
said). Publishes the words for the target through one `refexp.Speaker` (`expression`, only
when they change; `expression_info`, JSON, every frame), and for each heard utterance either
the object meant (`resolved`, its `vision_msgs/Detection2D` with its id) or a `question`.

Bad input never stops the node: a message that cannot be used is logged once per kind of
problem and skipped (the rest of its frame is used when it can be).
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

from .._refexp import label_key
from ..errors import RefexpError
from ..listen import clarify
from ..model import Model
from ..options import Options
from ..speaker import Speaker
from .messages import Frame, depth_of, frame_of, read_labels, stamp_of

__all__ = ["PARAMETERS", "RefexpNode", "main"]

#: Every parameter, with its default (topics are relative to the node's namespace).
PARAMETERS: dict[str, Any] = {
    "method": "checked",
    "threshold": 0.5,
    "min_lead": -1.0,  # below 0: the speaker's default
    "frame": "camera",
    "personal": False,
    "view": "image",
    "model": "",  # a weights file; empty: the bundled model
    "labels": "",  # a label file for numeric class ids; empty: class_id is the label
    "score_threshold": 0.0,
    "image_width": 0.0,  # used until a camera_info arrives
    "image_height": 0.0,
    "detections_topic": "detections",
    "camera_info_topic": "camera_info",
    "depth_topic": "",  # empty: no depth
    "target_topic": "target",
    "heard_topic": "heard",
    "expression_topic": "expression",
    "expression_info_topic": "expression_info",
    "resolved_topic": "resolved",
    "question_topic": "question",
}


def _node_class() -> Any:
    """The node class, made on first use (rclpy is an optional extra)."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import CameraInfo, Image
    from std_msgs.msg import String
    from vision_msgs.msg import Detection2D, Detection2DArray

    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)

    class _RefexpNode(Node):
        def __init__(self, name: str = "refexp", **kwargs: Any) -> None:
            super().__init__(name, **kwargs)
            for k, v in PARAMETERS.items():
                self.declare_parameter(k, v)
            p = {k: self.get_parameter(k).value for k in PARAMETERS}
            self.p = p
            lead = None if float(p["min_lead"]) < 0 else float(p["min_lead"])
            self.options = Options(
                method=p["method"], threshold=p["threshold"], min_lead=lead,
                frame=p["frame"], personal=p["personal"], view=p["view"],
            )  # fmt: skip
            self.model = Model(p["model"]) if p["model"] else Model.default()
            self.labels = read_labels(p["labels"]) if p["labels"] else None
            w, h = float(p["image_width"]), float(p["image_height"])
            self.image_size: tuple[float, float] | None = (w, h) if w > 0 and h > 0 else None
            self.speaker = Speaker(model=self.model, options=self.options)
            self.lock = threading.Lock()
            self.warned: set[str] = set()
            self.track_of: dict[str, int] = {}
            self.target: str | None = None
            self.last_words: str | None = None
            self.depth: Any = None
            self.latest: tuple[Any, Frame, list[float] | None] | None = None
            self.pub_words = self.create_publisher(String, p["expression_topic"], reliable)
            self.pub_info = self.create_publisher(String, p["expression_info_topic"], reliable)
            self.pub_resolved = self.create_publisher(Detection2D, p["resolved_topic"], reliable)
            self.pub_question = self.create_publisher(String, p["question_topic"], reliable)
            self.create_subscription(
                Detection2DArray, p["detections_topic"], self.on_detections, qos_profile_sensor_data
            )
            self.create_subscription(CameraInfo, p["camera_info_topic"], self.on_camera, reliable)
            if p["depth_topic"]:
                self.create_subscription(
                    Image, p["depth_topic"], self.on_depth, qos_profile_sensor_data
                )
            self.create_subscription(String, p["target_topic"], self.on_target, reliable)
            self.create_subscription(String, p["heard_topic"], self.on_heard, reliable)

        # -- logging -----------------------------------------------------------------------

        def warn_once(self, kind: str, detail: str) -> None:
            """Logs the first message of each kind of problem (the node goes on)."""
            if kind not in self.warned:
                self.warned.add(kind)
                self.get_logger().warning(f"{kind}: {detail} (skipped; said once per kind)")

        # -- inputs ------------------------------------------------------------------------

        def on_camera(self, msg: Any) -> None:
            if msg.width > 0 and msg.height > 0:
                self.image_size = (float(msg.width), float(msg.height))
            else:
                self.warn_once("camera_info without a size", f"{msg.width} x {msg.height}")

        def on_depth(self, msg: Any) -> None:
            self.depth = msg

        def on_target(self, msg: Any) -> None:
            with self.lock:
                self.target = msg.data.strip() or None
                self.last_words = None

        def track(self, frame: Frame) -> list[int] | None:
            """Integer track ids for the frame's detection ids (None when any is empty)."""
            if any(not i for i in frame.ids) or len(set(frame.ids)) != len(frame.ids):
                return None
            return [self.track_of.setdefault(i, len(self.track_of)) for i in frame.ids]

        def target_index(self, frame: Frame) -> tuple[int | None, int | None]:
            """(index in the frame, track id) of the target."""
            t = self.target
            if t is None:
                return None, None
            if t in frame.ids:
                return frame.ids.index(t), None
            if t in self.track_of:  # a detection id not seen in this frame: remembered
                return None, self.track_of[t]
            name, _, k = t.rpartition(" ")
            name, k = (name, k) if k.isdigit() else (t, "0")
            key = label_key(name)
            same = [i for i, v in enumerate(frame.labels) if label_key(v) == key]
            same.sort(key=lambda i: frame.boxes[i][0] + frame.boxes[i][2])
            if int(k) < len(same):
                return same[int(k)], None
            self.warn_once("target not in view", repr(t))
            return None, None

        def on_detections(self, msg: Any) -> None:
            started = time.perf_counter()
            try:
                self.process(msg, started)
            except RefexpError as e:
                self.warn_once(type(e).__name__, str(e))
            except Exception as e:
                self.warn_once("unexpected " + type(e).__name__, str(e))

        def process(self, msg: Any, started: float) -> None:
            frame = frame_of(msg, self.labels, float(self.p["score_threshold"]))
            for kind, detail in frame.dropped:
                self.warn_once(kind, detail)
            if self.image_size is None:
                self.warn_once("no image size", "set image_width/height or publish camera_info")
                return
            if not frame.boxes:
                return
            depth = None
            if self.depth is not None:
                try:
                    depth = depth_of(self.depth, frame.boxes, self.image_size)
                except RefexpError as e:
                    self.warn_once("depth", str(e))
            with self.lock:
                self.latest = (msg, frame, depth)
                index, remembered = self.target_index(frame)
                if index is None and remembered is None:
                    return
                ids = self.track(frame)
                t0 = time.perf_counter()
                said = self.speaker.describe(
                    frame.boxes, frame.labels, index, track_ids=ids,
                    target_track=remembered, frame_id=stamp_of(msg.header),
                    image_size=self.image_size, depth=depth,
                )  # fmt: skip
                refexp_s = time.perf_counter() - t0
                changed = said.text != self.last_words
                self.last_words = said.text
            if changed:
                self.pub_words.publish(String(data=said.text))
            info = {
                "text": said.text, "form": said.form, "unique": said.unique, "lead": said.lead,
                "continuity": said.continuity, "target": self.target,
                "stamp": stamp_of(msg.header), "changed": changed,
                "refexp_us": 1e6 * refexp_s, "callback_us": 1e6 * (time.perf_counter() - started),
            }  # fmt: skip
            self.pub_info.publish(String(data=json.dumps(info)))

        def on_heard(self, msg: Any) -> None:
            try:
                self.answer(msg.data)
            except RefexpError as e:
                self.warn_once(type(e).__name__, str(e))
            except Exception as e:
                self.warn_once("unexpected " + type(e).__name__, str(e))

        def answer(self, words: str) -> None:
            with self.lock:
                latest = self.latest
            if latest is None or self.image_size is None:
                self.pub_question.publish(String(data="I don't see anything yet."))
                return
            det_msg, frame, depth = latest
            c = clarify(
                words, frame.boxes, frame.labels, model=self.model, options=self.options,
                image_size=self.image_size, depth=depth,
            )  # fmt: skip
            if c.question is None and c.resolution.referent is not None:
                det = det_msg.detections[frame.source[c.resolution.referent]]
                self.pub_resolved.publish(det)
            else:
                self.pub_question.publish(String(data=c.question or ""))

    return _RefexpNode


def RefexpNode(**kwargs: Any) -> Any:
    """The node (see the module docs); ``kwargs`` go to `rclpy.node.Node` (``context=``,
    ``parameter_overrides=``, ...)."""
    return _node_class()(**kwargs)


def executor() -> Any:
    """The executor the node spins in: rclpy's single-threaded one. (rclpy 9's experimental
    events executor was measured here too: it spins a core at 100 % and ignores SIGTERM.)"""
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def main(args: list[str] | None = None) -> int:
    """Runs the node until interrupted: ``refexp ros --ros-args -p method:=checked``."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args)
    node = RefexpNode()
    try:
        rclpy.spin(node, executor=executor())
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
