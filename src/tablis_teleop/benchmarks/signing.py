"""Benchmark: the cost of signing and checking one link frame (issue 18 item 2).

    ./bringup_scripts/teleop bench signing [--count 20000]

Times :meth:`Signer.sign` and :meth:`Verifier.verify` per message for the
sizes of the streams that cross the link (serialized CDR bytes): a delay
probe (~100 B), the slave's limb wrenches and floor heights (~500 B), a
MasterState (~900 B) and a 4 KB message for scale. Prints p50 / p99 in µs of
one call each, measured with ``time.perf_counter_ns`` around every call. The
gateway's own cost per message (a raw rclpy subscription, a publish) comes on
top; ``teleop bench timing`` measures whole graphs.
"""

from __future__ import annotations

import argparse
import secrets
import time
from collections.abc import Sequence

import numpy as np

from tablis_teleop.core.network.signing import TICKS_PER_S, Frame, Signer, Verifier, channel_of
from tablis_teleop.topics import MASTER_STATE

SIZES = {"DelayProbe": 100, "LimbWrenches": 500, "MasterState": 900, "4 KB": 4096}


def measure(size: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-call sign and verify times (ns) of ``count`` frames of ``size`` payload bytes."""
    key = secrets.token_bytes(32)
    signer, verifier = Signer(key, 1), Verifier(key, peer_link_id=1, own_link_id=2)
    payload = secrets.token_bytes(size)
    channel = channel_of(MASTER_STATE)
    sign_ns, verify_ns = np.empty(count), np.empty(count)
    now = time.time_ns() // (1_000_000_000 // TICKS_PER_S)
    for k in range(count):
        t0 = time.perf_counter_ns()
        frame = signer.sign(channel, payload, now + k)
        t1 = time.perf_counter_ns()
        result = verifier.verify(frame, now + k)
        t2 = time.perf_counter_ns()
        assert isinstance(result, Frame)
        sign_ns[k], verify_ns[k] = t1 - t0, t2 - t1
    return sign_ns, verify_ns


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table; returns 0."""
    parser = argparse.ArgumentParser(
        prog="teleop bench signing", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--count", type=int, default=20000, help="frames per size")
    args = parser.parse_args(argv)
    print(f"{'message':14s} {'bytes':>6s}  sign p50/p99 us  verify p50/p99 us")
    for name, size in SIZES.items():
        sign_ns, verify_ns = measure(size, args.count)
        s50, s99 = np.percentile(sign_ns, [50, 99]) / 1e3
        v50, v99 = np.percentile(verify_ns, [50, 99]) / 1e3
        print(f"{name:14s} {size:6d}  {s50:6.1f} / {s99:6.1f}    {v50:6.1f} / {v99:6.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
