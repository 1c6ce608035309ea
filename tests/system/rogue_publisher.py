"""A rogue on the link: no key, plain rclpy, run inside a host's namespace by a test.

    python rogue_publisher.py SECONDS RATE_HZ

Publishes, RATE_HZ times a second for SECONDS (wall), what a process that can
reach the link's traffic would try: a MasterState whose left hand is 8.7 m
up (straight at the slave's tracker input), and LinkFrames on both of the
master gateway's link topics — raw message bytes (unsigned), frames with a
made-up tag (forged) and copies of the master gateway's own frames
(replayed). Prints one JSON line with what it sent.
"""

from __future__ import annotations

import array
import json
import struct
import sys
import time

import rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from tablis_interfaces.msg import LinkFrame, MasterState

ROGUE_HAND_Z_M = 8.7


def main() -> int:
    seconds, rate_hz = float(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("rogue")
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT
    )
    state_pub = node.create_publisher(MasterState, "/master/state", qos)
    frame_pubs = [
        node.create_publisher(LinkFrame, f"/link/master/{s}", qos)
        for s in ("reliable", "best_effort")
    ]
    captured: list[bytes] = []

    def capture(msg: LinkFrame) -> None:
        frame = bytes(msg.frame)
        if frame.startswith(b"TT") and frame[-16:] != bytes(16):  # the gateway's, not ours
            captured[:] = [frame]

    node.create_subscription(LinkFrame, "/link/master/best_effort", capture, qos)
    bogus = MasterState()
    bogus.header.stamp.sec = 5  # in the middle of the run's sim time
    bogus.left_hand.position.z = bogus.left_hand_world.position.z = ROGUE_HAND_Z_M
    for pose in (bogus.left_hand, bogus.right_hand, bogus.left_foot, bogus.right_foot):
        pose.orientation.w = 1.0
    raw = serialize_message(bogus)
    sent = {"master_state": 0, "unsigned": 0, "forged": 0, "replayed": 0}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        state_pub.publish(bogus)
        sent["master_state"] += 1
        # A well-formed frame from the master's best-effort link id, with a made-up tag.
        stamp = (time.time_ns() // 10_000).to_bytes(6, "big")
        forged = struct.pack(">2sBBH6sI", b"TT", 1, 129, 1, stamp, len(raw)) + raw + bytes(16)
        for pub in frame_pubs:
            pub.publish(LinkFrame(frame=array.array("B", raw)))
            pub.publish(LinkFrame(frame=array.array("B", forged)))
            sent["unsigned"] += 1
            sent["forged"] += 1
            if captured:
                pub.publish(LinkFrame(frame=array.array("B", captured[-1])))
                sent["replayed"] += 1
        rclpy.spin_once(node, timeout_sec=1.0 / rate_hz)
    print(json.dumps(sent), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
