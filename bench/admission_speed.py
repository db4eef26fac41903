"""What a message refused by where_fusion's admission costs in the node's receive thread,
per message, for frames of 1 to 20 humans (with joints): a flood beyond ``~max_rate``.

- typed: the subscriber of a DetectionArray type, as before: rospy decodes every message
  (genpy ``deserialize``), then admission refuses it;
- raw: the node's rospy.AnyMsg subscriber: the stamp, frame and sensor are read off the
  first bytes (``frame_of``) and admission refuses it; nothing else is decoded.

rospy's own work per message (reading the socket, framing) comes on top of both and is the
same for both. No master: the node's take_message on a warmed fusion core. Median of
--repeats runs of --messages refusals each.

Run: tools/env.sh python3 bench/admission_speed.py [--messages 5000] [--repeats 5]
"""
from __future__ import annotations

import argparse
import io
import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import add_repeats  # noqa: E402
from where_pkg.layout import load_layout  # noqa: E402

HUMANS = (1, 8, 20)


def frame_bytes(layout, humans: int, stamp: float) -> bytes:
    """A serialised id1 frame of ``humans`` people, each with three joints."""
    import rospy
    from where_pkg.detections import Detection
    from where_pkg.ros.convert import detections_to_msg

    box, joints = (100.0, 50.0, 60.0, 200.0), ("head", "left_hand", "right_hand")
    people = [Detection("id1", f"p{k:02d}", (0.1 * k - 1.0, 0.0, 2.5), box, 0.9,
                        ((0.1 * k - 1.0, -0.6, 2.5),) * 3, joints) for k in range(humans)]
    buffer = io.BytesIO()
    detections_to_msg("id1", "id1_optical_frame", rospy.Time.from_sec(stamp),
                      people).serialize(buffer)
    return buffer.getvalue()


def flooded_core(layout, now: float):
    """A core whose id1 has used up its ~max_rate bucket: every next message is a flood."""
    from where_pkg.live.admission import LiveConfig
    from where_pkg.live.core import FusionCore

    core = FusionCore(layout, LiveConfig(max_rate=1.0))
    unit = core.live.units["id1"]
    unit.tokens, unit.token_time = 0.0, now
    return core


def per_message_us(kind: str, buff: bytes, layout, messages: int) -> float:
    import rospy
    from where_pkg.ros.convert import detection_array_from_bytes
    from where_pkg.ros.fusion_node import take_message

    now = 1000.0
    core = flooded_core(layout, now)
    header = {"callerid": "/id1/where_unit"}
    start = time.perf_counter()
    for k in range(messages):
        t = now + 1e-6 * k            # a 1 MHz flood: the bucket never refills a token
        if kind == "typed":
            detection_array_from_bytes(buff)          # what rospy did for every message
        raw = rospy.AnyMsg()
        raw._buff, raw._connection_header = buff, header
        reason = take_message(core, "id1", raw, t)
        assert reason is not None and reason.startswith("flood"), reason
    return (time.perf_counter() - start) / messages * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=5000, help="refusals per run")
    add_repeats(parser, default=5)
    args = parser.parse_args(argv)
    if args.messages < 1:
        parser.error(f"--messages: must be >= 1, got {args.messages}")
    layout = load_layout(os.path.join(ROOT, "config", "paper.yaml"))
    print(f"{os.cpu_count()} cores; {time.strftime('%Y-%m-%d')}; median of {args.repeats} "
          f"runs of {args.messages} refused messages\n")
    print("| humans | bytes | typed (decode, refuse) µs | raw (read header, refuse) µs "
          "| ratio | a 1 kHz flood, raw: % of a core |")
    print("|---:|---:|---:|---:|---:|---:|")
    for humans in HUMANS:
        buff = frame_bytes(layout, humans, 999.9)
        figures = {kind: statistics.median(per_message_us(kind, buff, layout, args.messages)
                                           for _ in range(args.repeats))
                   for kind in ("typed", "raw")}
        print(f"| {humans} | {len(buff)} | {figures['typed']:.1f} | {figures['raw']:.1f} | "
              f"{figures['typed'] / figures['raw']:.1f} | {figures['raw'] / 10:.2f} % |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
