"""``teleop mode``: ask the running graph's teleop_mode node for a mode change.

One SetTeleopMode call on ``/teleop/set_mode`` (teleop_mode's service; on
the master host of a two-host graph its gateway's, which forwards the
request signed to the slave's teleop_mode and returns its answer):
``teleop mode DUAL_ARM`` switches the task-oriented dual-arm option on,
``teleop mode UNKNOWN_TERRAIN --off`` switches that option off, ``teleop
mode HOLD`` / ``SYNC`` / ``ESTOP`` / ``IDLE`` change the state. With
``--at-s T`` the call waits until the slave's clock (``--clock-topic``,
lockstep graphs) reaches sim time T, so a scripted experiment switches at
the same point of the run on a slow or a fast machine.

Prints one line with the answer (accepted, reason, the options after it)
and exits 0 only when the request was accepted; a refused request (e.g.
releasing the dual-arm mode while carrying) exits 1 with the node's reason;
no clock or no service within ``--timeout-s`` exits 1 too. Discovery stays
on this machine unless the environment says otherwise
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` is the default of ``teleop``);
``--domain-id`` must match the graph's (``teleop run`` prints it). In an
emulated two-host run, run the command in either host's network namespace
(``ip netns exec <master ns> teleop mode ESTOP``).
"""

from __future__ import annotations

import argparse
import os
import time

from tablis_teleop.topics import CLOCK, TELEOP_SET_MODE

MODES = ("IDLE", "SYNC", "DUAL_ARM", "UNKNOWN_TERRAIN", "HOLD", "ESTOP")
OPTIONS = ("DUAL_ARM", "UNKNOWN_TERRAIN")  # switched on / off (``enable``); the rest are states


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``teleop mode`` arguments."""
    parser.add_argument("mode", choices=MODES, help="SetTeleopMode constant")
    parser.add_argument("--off", action="store_true", help="switch the option off (DUAL_ARM, "
                        "UNKNOWN_TERRAIN)")  # fmt: skip
    parser.add_argument("--at-s", type=float, default=None, help="wait for this sim time first")
    parser.add_argument("--clock-topic", default=CLOCK, help="the slave's clock (for --at-s)")
    parser.add_argument("--timeout-s", type=float, default=60.0, help="wall s to wait in all")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID of the graph")


def request_mode(mode: str, enable: bool, at_s: float | None = None, timeout_s: float = 60.0,
                 clock_topic: str = CLOCK) -> int:  # fmt: skip
    """Call /teleop/set_mode (once the clock reaches ``at_s``); print the answer; 0 iff ok."""
    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from tablis_interfaces.srv import SetTeleopMode

    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r} (known: {', '.join(MODES)})")
    rclpy.init()
    node = rclpy.create_node("teleop_mode_request")
    now = {"t_s": -1.0}

    def on_clock(msg: Clock) -> None:
        now["t_s"] = msg.clock.sec + msg.clock.nanosec * 1e-9

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.BEST_EFFORT)  # fmt: skip
    node.create_subscription(Clock, clock_topic, on_clock, qos)
    client = node.create_client(SetTeleopMode, TELEOP_SET_MODE)
    deadline = time.monotonic() + timeout_s
    try:
        while at_s is not None and now["t_s"] < at_s and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        if at_s is not None and now["t_s"] < at_s:
            print(f"mode: no {clock_topic} >= {at_s} s within {timeout_s} s", flush=True)
            return 1
        if not client.wait_for_service(timeout_sec=max(deadline - time.monotonic(), 1.0)):
            domain = os.environ.get("ROS_DOMAIN_ID", "0")
            print(f"mode: no /teleop/set_mode service within {timeout_s} s (is the graph "
                  f"running in domain {domain}?)", flush=True)  # fmt: skip
            return 1
        sent = f"at sim {now['t_s']:.3f} s" if now["t_s"] >= 0.0 else "(no clock heard)"
        request = SetTeleopMode.Request(mode=getattr(SetTeleopMode.Request, mode), enable=enable)
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
        answer = future.result()
        if answer is None:
            print(f"mode: {mode} sent {sent}: no answer", flush=True)
            return 1
        asked = f"{mode} {'on' if enable else 'off'}" if mode in OPTIONS else mode
        print(f"mode: {asked} sent {sent}: accepted={answer.accepted} "
              f"dual_arm={answer.dual_arm} unknown_terrain={answer.unknown_terrain} "
              f"reason={answer.reason!r}", flush=True)  # fmt: skip
        return 0 if answer.accepted else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(args: argparse.Namespace) -> int:
    """``teleop mode`` from parsed arguments."""
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    return request_mode(args.mode, not args.off, args.at_s, args.timeout_s, args.clock_topic)
