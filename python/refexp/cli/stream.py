"""The robot loop from recorded frames: replay."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator
from typing import Any

from ..errors import InputError
from .common import add_speaking, command, model_of, numbers, options_of

REPLAY = """\
examples:
  refexp replay examples/stream.jsonl --target-track 2
  refexp replay frames.jsonl --target-track 7 --iou --frame facing --json
  refexp replay --bag recording/ --topic /detections --image-size 640,480 --target-track 7

FRAMES.jsonl holds one scene per line (the scene-file schema, see refexp.scene_file), each
object with an integer "track" id and optionally a "depth" in metres. Every frame goes
through one refexp.Speaker; the object with --target-track is described. Prints one line
per frame (frame number, continuity, words; "*" marks a change of words) and a summary.
--iou hands the speaker no track ids: it matches objects by IoU itself (the target is still
found by its id in the file). A --target-track that no frame holds is an error. Each line
is one frame (its line number is the frame's id).

--bag reads a ROS 2 bag (a folder, sqlite3 or MCAP; the ros-bags extra, no ROS install):
the vision_msgs/Detection2DArray messages of --topic, the class of each detection its first
hypothesis' class_id (through --labels, a label file, when the ids are numbers), its id the
track id, --image-size the camera's image size in pixels. Each message is a frame (its
stamp is the frame's id).
"""


def add(sub: Any) -> None:
    r = command(
        sub,
        "replay",
        "run a recorded stream of detections through refexp.Speaker",
        REPLAY,
        run_replay,
    )
    r.add_argument("frames", nargs="?", help="JSON Lines file: one scene per frame")
    r.add_argument("--target-track", required=True, help="track id of the object")
    r.add_argument("--bag", help="a ROS 2 bag instead of a JSON Lines file")
    r.add_argument("--topic", default="/detections", help="the bag's Detection2DArray topic")
    r.add_argument("--image-size", type=numbers(2), help="W,H in pixels (for --bag)")
    r.add_argument("--labels", help="label file: class id -> name (for --bag)")
    r.add_argument("--iou", action="store_true", help="match objects by IoU, not by track id")
    add_speaking(r, threshold=False)
    r.add_argument("--switch-after", type=int, default=10, help="frames a better choice holds")
    r.add_argument("--json", action="store_true", help="print one JSON object per frame")


def _json_frames(args: argparse.Namespace) -> Iterator[tuple[Any, dict[str, Any], list[Any]]]:
    """(frame id, describe keywords, track ids) of each line of a JSON Lines file."""
    from ..data.scene_file import parse_scene_text, read_lines

    for number, line in read_lines(args.frames):
        scene = parse_scene_text(line, f"{args.frames}:{number}")
        if scene.track_ids is None:
            raise InputError(f"{args.frames}:{number}: every object needs a 'track' id for replay")
        kw = {"boxes": scene.boxes, "labels": scene.labels, "depth": scene.depth, **scene.kwargs()}
        yield number, kw, [str(i) for i in scene.track_ids]


def _bag_frames(args: argparse.Namespace) -> Iterator[tuple[Any, dict[str, Any], list[Any]]]:
    """The same for the Detection2DArray messages of a ROS 2 bag."""
    from ..ros.bag import detection_messages
    from ..ros.messages import frame_of, read_labels, stamp_of

    if args.image_size is None:
        raise InputError("--bag needs --image-size W,H (the camera's image size in pixels)")
    labels = read_labels(args.labels) if args.labels else None
    warned: set[str] = set()
    for _, msg in detection_messages(args.bag, args.topic):
        frame = frame_of(msg, labels)
        for kind, detail in frame.dropped:
            if kind not in warned:
                warned.add(kind)
                print(f"refexp: skipped: {kind}: {detail}", file=sys.stderr)
        kw = {"boxes": frame.boxes, "labels": frame.labels, "image_size": args.image_size}
        yield stamp_of(msg.header), kw, frame.ids


def run_replay(args: argparse.Namespace) -> int:
    from ..speaker import Speaker

    if (args.frames is None) == (args.bag is None):
        raise InputError("give a JSON Lines file or --bag, not both or neither")
    source = args.bag or args.frames
    speaker = Speaker(
        model=model_of(args), options=options_of(args), switch_after=args.switch_after
    )
    frames = said = changes = 0
    last = None
    tracks: dict[str, int] = {}
    reader = _bag_frames(args) if args.bag else _json_frames(args)
    for number, kw, ids in reader:
        frames += 1
        if args.target_track not in ids:
            row: dict[str, Any] = {"frame": frames, "text": None, "continuity": "not in view"}
        else:
            track_ids = [tracks.setdefault(i, len(tracks)) for i in ids]
            now = speaker.describe(
                kw.pop("boxes"),
                kw.pop("labels"),
                ids.index(args.target_track),
                track_ids=None if args.iou else track_ids,
                frame_id=number,
                **kw,
            )
            said += 1
            changed = last is not None and now.text != last
            changes += changed
            last = now.text
            row = {
                "frame": frames,
                "text": now.text,
                "continuity": now.continuity,
                "changed": changed,
            }
        if args.json:
            print(json.dumps(row))
        else:
            mark = "*" if row.get("changed") else " "
            print(f"{row['frame']:>5} {mark} {row['continuity']:<12} {row['text'] or ''}")
    if frames and not said:
        raise InputError(f"no frame of {source} holds track {args.target_track}")
    if not args.json:
        print(
            f"{frames} frames, target in view in {said}, {changes} changes of words",
            file=sys.stderr,
        )
    return 0
