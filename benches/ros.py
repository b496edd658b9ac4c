"""The ROS 2 node's latency on loopback: from publishing a Detection2DArray to receiving the
words.

The node runs as its own process (`refexp ros`), as on a robot. This process publishes a
20-object scene (the README's six objects and 14 more, jittered per frame, with detection
ids) at --rate Hz for --seconds, and receives the node's `expression_info` for each frame.

Reported: the latency from publishing to receiving (p50, p99; the message's stamp is the
publishing time), refexp's own share of it (the time inside `Speaker.describe`, which the
node reports per frame), the node's CPU time per frame (from /proc), messages lost, and the
node's resident memory at the start and at the end.

    python benches/ros.py                      # 30 Hz for 60 s
    python benches/ros.py --seconds 10 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np

OBJECTS = 20


def scene(seed: int = 0) -> tuple[np.ndarray, list[str]]:
    rng = np.random.default_rng(seed)
    boxes = [[437, 110, 527, 205], [9, 241, 123, 399], [500, 272, 592, 430],
             [142, 266, 218, 333], [75, 5, 183, 218], [261, 159, 422, 217]]  # fmt: skip
    labels = ["cup", "banana", "banana", "apple", "bottle", "scissors"]
    extra = ["cup", "book", "bowl", "bottle", "spoon", "knife", "cup"]
    while len(boxes) < OBJECTS:
        x, y = rng.uniform(0, 560), rng.uniform(0, 500)
        boxes.append([x, y, x + rng.uniform(20, 80), y + rng.uniform(20, 70)])
        labels.append(extra[len(boxes) % len(extra)])
    return np.asarray(boxes, np.float64), labels


def proc_stats(pid: int) -> tuple[float, int]:
    """(CPU seconds, resident kB) of a process."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    tick = os.sysconf("SC_CLK_TCK")
    cpu = (int(fields[11]) + int(fields[12])) / tick
    rss = next(
        int(line.split()[1])
        for line in Path(f"/proc/{pid}/status").read_text().splitlines()
        if line.startswith("VmRSS:")
    )
    return cpu, rss


def run(rate: float, seconds: float) -> dict[str, Any]:
    ns = "/bench" + uuid.uuid4().hex[:6]
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")})
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    node = subprocess.Popen(
        [sys.executable, "-m", "refexp.ros", "--ros-args", "-r", f"__ns:={ns}",
         "-p", "image_width:=640.0", "-p", "image_height:=576.0"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from std_msgs.msg import String
    from vision_msgs.msg import Detection2DArray

    from refexp.ros.messages import detection_array

    rclpy.init()
    bench = rclpy.create_node("bench", namespace=ns)
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    det_pub = bench.create_publisher(Detection2DArray, "detections", qos_profile_sensor_data)
    target_pub = bench.create_publisher(String, "target", reliable)
    received: list[tuple[float, dict[str, Any]]] = []
    bench.create_subscription(
        String, "expression_info", lambda m: received.append((time.time(), json.loads(m.data))),
        reliable,
    )  # fmt: skip
    from refexp.ros.node import executor as make_executor

    executor = make_executor()
    executor.add_node(bench)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    try:
        end = time.monotonic() + 30
        while det_pub.get_subscription_count() == 0 or target_pub.get_subscription_count() == 0:
            if time.monotonic() > end or node.poll() is not None:
                raise SystemExit(
                    f"the node did not come up: {node.stderr.read() if node.stderr else ''}"
                )
            time.sleep(0.05)
        target_pub.publish(String(data="2"))
        base, labels = scene()
        size = np.repeat(base[:, 2:] - base[:, :2], 2, axis=1)
        rng = np.random.default_rng(1)

        def send(msg: Detection2DArray) -> None:
            """Stamps the message with the time of publishing, and publishes it."""
            now = time.time()
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(now), int((now % 1) * 1e9)
            det_pub.publish(msg)

        def message(k: int) -> Detection2DArray:
            boxes = base + rng.normal(0, 0.01, base.shape) * size
            return detection_array(boxes, labels, [str(i) for i in range(len(labels))], 0.9)

        # Warm up (discovery, the first frames), then measure.
        for k in range(30):
            send(message(k))
            time.sleep(1 / rate)
        time.sleep(0.5)
        received.clear()
        cpu0, rss0 = proc_stats(node.pid)
        frames = int(rate * seconds)
        start = time.monotonic()
        for k in range(frames):
            send(message(k))
            next_at = start + (k + 1) / rate
            time.sleep(max(0.0, next_at - time.monotonic()))
        time.sleep(0.5)
        cpu1, rss1 = proc_stats(node.pid)
    finally:
        executor.shutdown()
        bench.destroy_node()
        rclpy.try_shutdown()
        node.terminate()
        node.wait(timeout=10)
    lat = np.array([(t - info["stamp"]) * 1000.0 for t, info in received])
    own = np.array([info["refexp_us"] / 1000.0 for _, info in received])
    callback = np.array([info["callback_us"] / 1000.0 for _, info in received])
    return {
        "rate_hz": rate,
        "seconds": seconds,
        "objects": OBJECTS,
        "published": frames,
        "received": len(received),
        "lost": frames - len(received),
        "latency_ms": {"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99))},
        "refexp_ms": {"p50": float(np.percentile(own, 50)), "p99": float(np.percentile(own, 99))},
        "callback_ms": {"p50": float(np.percentile(callback, 50))},
        "refexp_share_p50": float(np.median(own / lat)),
        "node_cpu_ms_per_frame": 1000.0 * (cpu1 - cpu0) / frames,
        "rss_kb": {"start": rss0, "end": rss1},
        "words": sorted({info["text"] for _, info in received}),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rate", type=float, default=30.0)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--json", help="write the report here")
    args = ap.parse_args()
    r = run(args.rate, args.seconds)
    print("| objects | rate | frames | lost | latency p50 | latency p99 | refexp p50 "
          "| refexp share "
          "| node CPU per frame | RSS start → end |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    print(
        f"| {r['objects']} | {r['rate_hz']:g} Hz | {r['published']} | {r['lost']} "
        f"| {r['latency_ms']['p50']:.2f} ms | {r['latency_ms']['p99']:.2f} ms "
        f"| {r['refexp_ms']['p50'] * 1000:.0f} µs | {100 * r['refexp_share_p50']:.1f} % "
        f"| {r['node_cpu_ms_per_frame']:.2f} ms | {r['rss_kb']['start'] / 1024:.1f} → "
        f"{r['rss_kb']['end'] / 1024:.1f} MiB |"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2))


if __name__ == "__main__":
    main()
