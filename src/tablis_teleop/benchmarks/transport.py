"""Transport benchmark: WholeBodyTargets round trip between two processes.

    ./bringup_scripts/teleop bench transport [--rate-hz 500] [--duration-s 10]
        [--link nominal] [--skip-two-host]

A pinger process publishes a full ``WholeBodyTargets`` (with a 4-stage trace)
at ``--rate-hz``; an echo process republishes each one at once; the pinger
times each round trip with CLOCK_MONOTONIC. Run twice: both processes on
loopback (host network, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST), then one in
each emulated host across the link (``--link`` profile; needs root). Prints
p50/p99/max (ms) and loss. Target on loopback: p99 < 2 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

PING_TOPIC = "/bench/targets"
ECHO_TOPIC = "/bench/targets_echo"


def _targets_msg(seq: int):
    from tablis_teleop.conversions import to_msg
    from tablis_teleop.core import types as ct

    trace = tuple(ct.StageStamp(f"stage{i}", i, i + 1, i + 2) for i in range(4))
    pose = ct.Pose.identity()
    return to_msg(ct.WholeBodyTargets(
        stamp_ns=0, seq=seq, com=pose, head=pose, left_hand=pose, right_hand=pose,
        left_foot=pose, right_foot=pose, left_foot_force_n=300.0, right_foot_force_n=300.0,
        trace=trace,
    ))  # fmt: skip


def _role_echo(duration_s: float) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from tablis_interfaces.msg import WholeBodyTargets

    from tablis_teleop.nodes.base import STREAM_QOS

    rclpy.init()
    node = rclpy.create_node("bench_echo")
    pub = node.create_publisher(WholeBodyTargets, ECHO_TOPIC, STREAM_QOS)
    node.create_subscription(WholeBodyTargets, PING_TOPIC, pub.publish, STREAM_QOS)
    print("ECHO READY", flush=True)
    deadline = time.monotonic() + duration_s
    try:
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # terminated by the benchmark driver: normal end
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _role_ping(rate_hz: float, duration_s: float, warmup_s: float) -> int:
    import rclpy
    from tablis_interfaces.msg import WholeBodyTargets

    from tablis_teleop.nodes.base import STREAM_QOS

    rclpy.init()
    node = rclpy.create_node("bench_ping")
    sent: dict[int, float] = {}
    rtts: list[float] = []
    pub = node.create_publisher(WholeBodyTargets, PING_TOPIC, STREAM_QOS)

    def on_echo(msg: WholeBodyTargets) -> None:
        t0 = sent.pop(msg.seq, None)
        if t0 is not None:
            rtts.append(time.monotonic() - t0)

    node.create_subscription(WholeBodyTargets, ECHO_TOPIC, on_echo, STREAM_QOS)
    # Wait until the echo answers (discovery), bounded.
    deadline = time.monotonic() + warmup_s
    seq = 0
    while time.monotonic() < deadline and not rtts:
        seq += 1
        sent[seq] = time.monotonic()
        pub.publish(_targets_msg(seq))
        rclpy.spin_once(node, timeout_sec=0.05)
    if not rtts:
        print(json.dumps({"error": "no echo within warm-up"}), flush=True)
        return 1
    sent.clear()
    rtts.clear()
    msg = _targets_msg(0)
    period_s = 1.0 / rate_hz
    t_next = time.monotonic()
    t_end = t_next + duration_s
    count = 0
    while time.monotonic() < t_end:
        now = time.monotonic()
        if now >= t_next:
            count += 1
            msg.seq = seq + count
            sent[msg.seq] = time.monotonic()
            pub.publish(msg)
            t_next += period_s
        rclpy.spin_once(node, timeout_sec=max(0.0, min(t_next - time.monotonic(), period_s)))
    drain_end = time.monotonic() + 0.5
    while time.monotonic() < drain_end and sent:
        rclpy.spin_once(node, timeout_sec=0.01)
    r = np.asarray(rtts) * 1e3
    result = {"sent": count, "received": len(r), "lost": count - len(r),
              "p50_ms": float(np.percentile(r, 50)), "p99_ms": float(np.percentile(r, 99)),
              "max_ms": float(r.max()), "mean_ms": float(r.mean())}  # fmt: skip
    print(json.dumps(result), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _run_pair(prefix_ping, prefix_echo, env, args) -> dict:
    me = [sys.executable, "-m", "tablis_teleop.benchmarks.transport"]
    echo = subprocess.Popen(
        [*prefix_echo, *me, "--role", "echo", "--duration-s", str(args.duration_s + 40)],
        env=env, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert echo.stdout is not None
        echo.stdout.readline()
        ping = subprocess.run(
            [*prefix_ping, *me, "--role", "ping", "--rate-hz", str(args.rate_hz),
             "--duration-s", str(args.duration_s)],
            env=env, capture_output=True, text=True, timeout=args.duration_s + 60,
        )  # fmt: skip
    finally:
        echo.terminate()
        echo.wait(10)
    lines = [line for line in ping.stdout.splitlines() if line.startswith("{")]
    if ping.returncode != 0 or not lines:
        return {"error": (ping.stdout + ping.stderr)[-500:]}
    return json.loads(lines[-1])


def main(argv: list[str] | None = None) -> int:
    """Benchmark entry point (see module docstring)."""
    p = argparse.ArgumentParser(prog="teleop bench transport", description=__doc__.split("\n\n")[0])
    p.add_argument("--rate-hz", type=float, default=500.0)
    p.add_argument("--duration-s", type=float, default=10.0)
    p.add_argument("--link", default="nominal", help="link profile for the two-host run")
    p.add_argument("--skip-two-host", action="store_true")
    p.add_argument("--role", choices=("ping", "echo"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.role == "echo":
        return _role_echo(args.duration_s)
    if args.role == "ping":
        return _role_ping(args.rate_hz, args.duration_s, warmup_s=20.0)

    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    results = {"loopback": _run_pair([], [], env, args)}
    if not args.skip_two_host:
        if os.geteuid() != 0:
            results[f"two hosts ({args.link})"] = {"error": "needs root for network namespaces"}
        else:
            from tablis_teleop.core.network.profiles import load_profile
            from tablis_teleop.orchestrator.graph import CONFIG_DIR
            from tablis_teleop.orchestrator.netns import EmulatedHosts

            profile = load_profile(CONFIG_DIR / "netem" / f"{args.link}.yaml")
            hosts = {"master": "10.231.250.1/24", "slave": "10.231.250.2/24"}
            ns_env = dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
                          FASTDDS_BUILTIN_TRANSPORTS="UDPv4")  # fmt: skip
            with EmulatedHosts(f"b{os.getpid() % 100000}", hosts, profile, seed=0) as net:
                results[f"two hosts ({args.link})"] = _run_pair(
                    net.exec_prefix("master"), net.exec_prefix("slave"), ns_env, args
                )
    print(f"\nWholeBodyTargets round trip, {args.rate_hz:g} Hz for {args.duration_s:g} s "
          f"({os.cpu_count()} cores, {os.uname().machine})")  # fmt: skip
    print(f"{'path':24s} {'sent':>6s} {'lost':>5s} {'p50 ms':>8s} {'p99 ms':>8s} {'max ms':>8s}")
    code = 0
    for name, r in results.items():
        if "error" in r:
            print(f"{name:24s} error: {r['error']}")
            code = 1
            continue
        print(f"{name:24s} {r['sent']:6d} {r['lost']:5d} {r['p50_ms']:8.3f} {r['p99_ms']:8.3f} "
              f"{r['max_ms']:8.3f}")  # fmt: skip
    return code


if __name__ == "__main__":
    raise SystemExit(main())
