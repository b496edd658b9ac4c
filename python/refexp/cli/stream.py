"""The robot loop from recorded frames: replay."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..errors import InputError
from .common import add_speaking, command, model_of, options_of

REPLAY = """\
examples:
  refexp replay examples/stream.jsonl --target-track 2
  refexp replay frames.jsonl --target-track 7 --iou --frame facing --json

FRAMES.jsonl holds one scene per line (the scene-file schema, see refexp.scene_file), each
object with an integer "track" id and optionally a "depth" in metres. Every frame goes
through one refexp.Speaker; the object with --target-track is described. Prints one line
per frame (frame number, continuity, words; "*" marks a change of words) and a summary.
--iou hands the speaker no track ids: it matches objects by IoU itself (the target is still
found by its id in the file). A --target-track that no frame holds is an error. Each line
is one frame (its line number is the frame's id).
"""


def add(sub: Any) -> None:
    r = command(
        sub,
        "replay",
        "run a recorded stream of detections through refexp.Speaker",
        REPLAY,
        run_replay,
    )
    r.add_argument("frames", help="JSON Lines file: one scene per frame")
    r.add_argument("--target-track", type=int, required=True, help="track id of the object")
    r.add_argument("--iou", action="store_true", help="match objects by IoU, not by track id")
    add_speaking(r, threshold=False)
    r.add_argument("--switch-after", type=int, default=10, help="frames a better choice holds")
    r.add_argument("--json", action="store_true", help="print one JSON object per frame")


def run_replay(args: argparse.Namespace) -> int:
    from ..data.scene_file import parse_scene_text, read_lines
    from ..speaker import Speaker

    speaker = Speaker(
        model=model_of(args), options=options_of(args), switch_after=args.switch_after
    )
    frames = said = changes = 0
    last = None
    for number, line in read_lines(args.frames):
        scene = parse_scene_text(line, f"{args.frames}:{number}")
        if scene.track_ids is None:
            raise InputError(f"{args.frames}:{number}: every object needs a 'track' id for replay")
        frames += 1
        if args.target_track not in scene.track_ids:
            row: dict[str, Any] = {"frame": frames, "text": None, "continuity": "not in view"}
        else:
            now = speaker.describe(
                scene.boxes,
                scene.labels,
                scene.track_ids.index(args.target_track),
                track_ids=None if args.iou else scene.track_ids,
                frame_id=number,
                depth=scene.depth,
                **scene.kwargs(),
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
        raise InputError(f"no frame of {args.frames} holds track {args.target_track}")
    if not args.json:
        print(
            f"{frames} frames, target in view in {said}, {changes} changes of words",
            file=sys.stderr,
        )
    return 0
