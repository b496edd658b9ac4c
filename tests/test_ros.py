"""The ROS 2 node with real ROS 2 (rclpy, Fast DDS, on loopback), and ROS 2 bags replayed.

Skipped with a reason without the ROS wheels and vision_msgs (`refexp ros-setup`);
``REFEXP_REQUIRE_ROS=1`` (set by ``.ci/run``) makes a missing ROS a failure.
"""

from __future__ import annotations

import json
import os
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import refexp

BOXES = np.array(
    [[437, 110, 527, 205], [9, 241, 123, 399], [500, 272, 592, 430],
     [142, 266, 218, 333], [75, 5, 183, 218], [261, 159, 422, 217]], np.float64
)  # fmt: skip
LABELS = ["cup", "banana", "banana", "apple", "bottle", "scissors"]
SIZE = (640.0, 576.0)


def need_ros() -> None:
    import importlib.util

    missing = [
        m for m in ("rclpy", "vision_msgs", "sensor_msgs") if not importlib.util.find_spec(m)
    ]
    if missing:
        reason = f"ROS 2 is not set up ({', '.join(missing)} missing): run refexp ros-setup"
        if os.environ.get("REFEXP_REQUIRE_ROS") == "1":
            pytest.fail(reason + " — REFEXP_REQUIRE_ROS=1 makes this a failure")
        pytest.skip(reason)


@pytest.fixture
def ros(tmp_path: Path) -> Iterator[dict[str, Any]]:
    """A ROS context of its own on loopback, an executor spinning in a thread, a namespace."""
    need_ros()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    os.environ["ROS_LOG_DIR"] = str(tmp_path / "ros-log")
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    executor = MultiThreadedExecutor(context=ctx)
    env: dict[str, Any] = {"context": ctx, "executor": executor, "nodes": [], "thread": None,
                           "ns": "/t" + uuid.uuid4().hex[:8]}  # fmt: skip
    try:
        yield env
    finally:
        executor.shutdown()
        if env["thread"] is not None:
            env["thread"].join(timeout=5)
        for n in env["nodes"]:
            n.destroy_node()
        ctx.try_shutdown()


def start(env: dict[str, Any], *nodes: Any) -> None:
    """Adds the nodes to the executor and spins it in a thread."""
    for n in nodes:
        env["nodes"].append(n)
        env["executor"].add_node(n)
    env["thread"] = threading.Thread(target=env["executor"].spin, daemon=True)
    env["thread"].start()


def refexp_node(env: dict[str, Any], **params: Any) -> Any:
    from rclpy.parameter import Parameter

    from refexp.ros.node import RefexpNode

    overrides = [Parameter("image_width", value=SIZE[0]), Parameter("image_height", value=SIZE[1])]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return RefexpNode(context=env["context"], namespace=env["ns"], parameter_overrides=overrides)


class Probe:
    """The test's node: publishes the inputs, records the outputs."""

    def __init__(self, env: dict[str, Any]) -> None:
        from rclpy.node import Node
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Image
        from std_msgs.msg import String
        from vision_msgs.msg import Detection2D, Detection2DArray

        self.node = Node("probe", context=env["context"], namespace=env["ns"])
        n = self.node
        self.det = n.create_publisher(Detection2DArray, "detections", qos_profile_sensor_data)
        self.depth = n.create_publisher(Image, "depth", qos_profile_sensor_data)
        self.target = n.create_publisher(String, "target", 10)
        self.heard = n.create_publisher(String, "heard", 10)
        self.got: dict[str, list[Any]] = {k: [] for k in ("words", "info", "resolved", "question")}
        outputs = [
            ("expression", String, "words"),
            ("expression_info", String, "info"),
            ("resolved", Detection2D, "resolved"),
            ("question", String, "question"),
        ]
        for topic, kind, key in outputs:
            n.create_subscription(kind, topic, lambda m, k=key: self.got[k].append(m), 10)

    def wait(self, until: Callable[[], bool], timeout: float = 10.0) -> None:
        end = time.monotonic() + timeout
        while not until():
            if time.monotonic() > end:
                raise AssertionError("timed out waiting for the node")
            time.sleep(0.005)

    def connected(self) -> None:
        for pub in (self.det, self.target, self.heard):
            self.wait(lambda p=pub: p.get_subscription_count() > 0)

    def say(self, pub: Any, text: str) -> None:
        from std_msgs.msg import String

        pub.publish(String(data=text))


def detections(boxes: np.ndarray, labels: list[str], ids: list[str], k: int) -> Any:
    """Frame k's Detection2DArray, stamped k / 30 s."""
    from refexp.ros.messages import detection_array

    msg = detection_array(boxes, labels, ids, score=0.9)
    msg.header.stamp.sec, msg.header.stamp.nanosec = k // 30, (k % 30) * 33_333_333
    return msg


def jittered(frames: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    size = np.repeat(BOXES[:, 2:] - BOXES[:, :2], 2, axis=1)
    return [BOXES + rng.normal(0, 0.02, BOXES.shape) * size for _ in range(frames)]


def as_sent(boxes: np.ndarray) -> list[list[float]]:
    """The boxes as the node reads them back from centre and size."""
    out = []
    for b in boxes:
        cx, cy = float(b[0] + b[2]) / 2, float(b[1] + b[3]) / 2
        sx, sy = float(b[2] - b[0]), float(b[3] - b[1])
        out.append([cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2])
    return out


def test_the_node_says_what_the_speaker_says_and_answers_what_it_hears(
    ros: dict[str, Any],
) -> None:
    node, probe = refexp_node(ros), Probe(ros)
    start(ros, node, probe.node)
    probe.connected()
    ids = [str(10 + k) for k in range(len(LABELS))]
    probe.say(probe.target, "12")  # the right banana's detection id
    probe.wait(lambda: node.target == "12")
    speaker = refexp.Speaker()
    expected = []
    for k, boxes in enumerate(jittered(20)):
        probe.det.publish(detections(boxes, LABELS, ids, k))
        probe.wait(lambda k=k: len(probe.got["info"]) == k + 1)
        e = speaker.describe(as_sent(boxes), LABELS, 2, image_size=SIZE,
                             track_ids=list(range(len(ids))), frame_id=k // 30 + (k % 30) * 33_333_333e-9)  # fmt: skip  # noqa: E501
        expected.append(e.text)
    said = [json.loads(m.data) for m in probe.got["info"]]
    assert [s["text"] for s in said] == expected
    assert said[0]["continuity"] == "new" and said[0]["target"] == "12"
    changes = [s["text"] for s in said if s["changed"]]
    probe.wait(lambda: len(probe.got["words"]) == len(changes))
    assert [m.data for m in probe.got["words"]] == changes
    # What a person says: resolved to the detection (its id), or a question.
    probe.say(probe.heard, "could you hand me the banana on the left?")
    probe.wait(lambda: len(probe.got["resolved"]) == 1)
    assert probe.got["resolved"][0].id == "11"
    probe.say(probe.heard, "the bananas")
    probe.wait(lambda: len(probe.got["question"]) == 1)
    assert probe.got["question"][0].data == "Do you mean the left banana or the right banana?"
    # A target by class and index (from the left), then one that is not in view.
    probe.say(probe.target, "banana 0")
    probe.wait(lambda: node.target == "banana 0")
    probe.det.publish(detections(BOXES, LABELS, ids, 99))
    probe.wait(lambda: len(probe.got["info"]) == 21)
    assert json.loads(probe.got["info"][-1].data)["text"] == "the left banana"


def test_bad_messages_are_skipped_and_logged_once(ros: dict[str, Any], tmp_path: Path) -> None:
    labels = tmp_path / "labels.txt"
    labels.write_text("\n".join(["cup", "banana", "apple", "bottle", "scissors"]))
    node, probe = refexp_node(ros, labels=str(labels), depth_topic="depth"), Probe(ros)
    warned: list[str] = []
    node.warn_once = lambda kind, detail: (kind not in warned) and warned.append(kind)
    start(ros, node, probe.node)
    probe.connected()
    probe.wait(lambda: probe.depth.get_subscription_count() > 0)
    probe.say(probe.target, "2")
    probe.wait(lambda: node.target == "2")
    class_ids = ["0", "1", "1", "2", "3", "4"]
    ids = [str(k) for k in range(6)]
    # A NaN box and an unknown class id: those detections are skipped, the rest described.
    bad = detections(BOXES, class_ids, ids, 0)
    bad.detections[4].bbox.size_x = float("nan")
    bad.detections[5].results[0].hypothesis.class_id = "77"
    probe.det.publish(bad)
    probe.wait(lambda: len(probe.got["info"]) == 1)
    assert {"bad box", "unknown class id"} <= set(warned)
    first = json.loads(probe.got["info"][0].data)
    assert first["text"] == refexp.describe(as_sent(BOXES[:4]), LABELS[:4], 2, image_size=SIZE).text
    # A depth image of the wrong size is skipped; the right size is used (16UC1 millimetres).
    from sensor_msgs.msg import Image

    def depth_image(w: int, h: int, mm: np.ndarray) -> Image:
        return Image(height=h, width=w, encoding="16UC1", is_bigendian=0, step=2 * w,
                     data=mm.astype("<u2").tobytes())  # fmt: skip

    probe.depth.publish(depth_image(10, 10, np.full((10, 10), 1000)))
    probe.wait(lambda: node.depth is not None)
    probe.det.publish(detections(BOXES, class_ids, ids, 1))
    probe.wait(lambda: len(probe.got["info"]) == 2)
    assert "depth" in warned
    mm = np.zeros((576, 640), np.uint16)  # zero: no reading, ignored
    metres = [1.0, 2.0, 0.8, 1.5, 3.0, 1.2]
    for b, m in zip(BOXES.astype(int), metres):
        mm[b[1] : b[3], b[0] : b[2]] = int(m * 1000)
    probe.depth.publish(depth_image(640, 576, mm))
    probe.wait(lambda: node.depth is not None and node.depth.width == 640)
    probe.det.publish(detections(BOXES, class_ids, ids, 2))
    probe.wait(lambda: len(probe.got["info"]) == 3)
    assert node.latest is not None and node.latest[2] is not None
    np.testing.assert_allclose(node.latest[2][:4], [1.0, 2.0, 0.8, 1.5], atol=0.01)
    # Heard words before anything is wrong never stop the node: it still answers.
    probe.say(probe.heard, "\x00\xff")
    probe.wait(lambda: len(probe.got["question"]) == 1)
    assert node.context.ok()


def test_a_bag_replays_as_the_speaker_says(tmp_path: Path) -> None:
    pytest.importorskip("rosbags", reason="the ros-bags extra (rosbags) is not installed")
    from refexp.cli import main
    from refexp.ros.bag import write_detections

    frames = jittered(15, seed=3)
    ids = [str(k) for k in range(6)]
    bag = write_detections(tmp_path / "recording", [(b, LABELS, ids) for b in frames])
    out = tmp_path / "out.jsonl"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["replay", "--bag", str(bag), "--image-size", "640,576",
                     "--target-track", "2", "--json"])  # fmt: skip
    assert code == 0
    rows = [json.loads(line) for line in buf.getvalue().splitlines()]
    speaker = refexp.Speaker()
    want = [speaker.describe(as_sent(b), LABELS, 2, image_size=SIZE, track_ids=list(range(6)),
                             frame_id=k).text for k, b in enumerate(frames)]  # fmt: skip
    assert [r["text"] for r in rows] == want
    out.write_text("")
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["replay", "--bag", str(bag), "--image-size", "640,576", "--topic", "/x",
                     "--target-track", "2"]) == 2  # fmt: skip
