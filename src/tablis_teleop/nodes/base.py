"""Shared plumbing of every node process: main loop, clocks, throttled diagnostics.

``run_node(factory)`` is the ``main()`` of every node module: it initialises
rclpy, builds the node, spins it, and maps failures to exit codes the
orchestrator understands:

* 0  clean shutdown (SIGINT/SIGTERM);
* 2  bad configuration (``ConfigError``: file/key/value printed on one line);
* 1  a lockstep stall (``LockstepStall``: the deadlock guard fired; stage, topic
     and stamp on one line), or anything else (a traceback: a bug; the
     orchestrator may restart the node).

The node is spun by :class:`~tablis_teleop.nodes.executor.LeanExecutor` (a
fraction of the stock executor's CPU per message) unless it has entities
that executor does not serve (service clients), or ``TABLIS_EXECUTOR=stock``
is set in the environment (for A/B measurements); then by rclpy's
SingleThreadedExecutor.

Profiling: with ``TABLIS_PROFILE_DIR`` set, each node's spin runs under
cProfile and writes ``<dir>/<node name>.pstats`` when the node stops
(``teleop bench timing --profile DIR`` sets it for a whole graph).
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.lockstep import LockstepStall
from tablis_teleop.nodes.executor import LeanExecutor, UnsupportedNode

EXIT_CONFIG_ERROR = 2
EXIT_FAILURE = 1
PROFILE_DIR_ENV = "TABLIS_PROFILE_DIR"

# Latest-sample streams: a late sample is worth less than the next one, so no
# retransmission (as the thesis' ROS link ran in UDP mode).
STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.BEST_EFFORT
)
# Events and slow state that must arrive (mode changes, statistics).
RELIABLE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=20, reliability=ReliabilityPolicy.RELIABLE
)


def wall_ns() -> int:
    """CLOCK_REALTIME in ns: comparable across processes and emulated hosts."""
    return time.time_ns()


def pace_report(node_name: str, steps: int, late: int) -> str:
    """End-of-run line of a realtime sim: whether it kept real time, with the share of late steps.

    ``late`` counts the steps taken after their wall-clock deadline (a realtime
    loop that cannot keep its pace runs them late or in a burst to catch up).
    """
    share = 100.0 * late / steps if steps else 0.0
    if late == 0:
        return f"[INFO] {node_name}: kept real time: 0 of {steps} steps late"
    return (
        f"[WARN] {node_name}: could not keep real time: {share:.1f} % of steps late "
        f"({late} of {steps})"
    )


def clamped_dt_s(stamp_ns: int, last_stamp_ns: int | None, period_s: float,
                 max_periods: float = 5.0) -> float:  # fmt: skip
    """Cycle length from consecutive input stamps, within [0.5, max_periods] periods.

    The first cycle (no previous stamp) is one period. Clamping keeps a dropped
    sample or a stamp jump from feeding a huge or zero dt to a core.
    """
    if last_stamp_ns is None:
        return period_s
    dt_s = (stamp_ns - last_stamp_ns) * 1e-9
    return min(max(dt_s, 0.5 * period_s), max_periods * period_s)


class RejectionCounter:
    """Counts rejected inputs per reason and logs them at most once per period."""

    def __init__(self, node: Node, what: str, period_s: float = 2.0) -> None:
        self._node = node
        self._what = what
        self._period_s = period_s
        self.count = 0
        self.by_field: dict[str, int] = {}

    def reject(self, error: InputRejected) -> None:
        """Count ``error`` and log it (throttled)."""
        self.count += 1
        self.by_field[error.field] = self.by_field.get(error.field, 0) + 1
        self._node.get_logger().warning(
            f"rejected {self._what} ({self.count} so far): {error}",
            throttle_duration_sec=self._period_s,
        )


def make_executor(node: Node) -> LeanExecutor | SingleThreadedExecutor:
    """The executor for ``node``'s process (see module docstring), ``node`` added."""
    if os.environ.get("TABLIS_EXECUTOR", "lean") != "stock":
        # A collecting node (the recorder) may ask to be served in batches.
        lean = LeanExecutor(getattr(node, "EXECUTOR_BATCH_S", 0.0))
        try:
            lean.add_node(node)
            return lean
        except UnsupportedNode:
            lean.shutdown()
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    return executor


@contextlib.contextmanager
def _profiled(name: str) -> Iterator[None]:
    """Profile the block with cProfile into $TABLIS_PROFILE_DIR/<name>.pstats when that is set."""
    out_dir = os.environ.get(PROFILE_DIR_ENV)
    if not out_dir:
        yield
        return
    import cProfile

    profile = cProfile.Profile()
    profile.enable()
    try:
        yield
    finally:
        profile.disable()
        os.makedirs(out_dir, exist_ok=True)
        profile.dump_stats(os.path.join(out_dir, f"{name}.pstats"))


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Run one node until shutdown; return the process exit code (see module docstring)."""
    # rclpy's default signal handlers turn SIGINT and SIGTERM (the
    # orchestrator's stop) into a shutdown, so spin() returns normally.
    rclpy.init(args=list(args) if args is not None else sys.argv)
    node = None
    try:
        node = factory()
        executor = make_executor(node)
        with _profiled(node.get_name()):
            executor.spin()
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr, flush=True)
        return EXIT_CONFIG_ERROR
    except LockstepStall as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        return EXIT_FAILURE
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A stop signal can invalidate the context in the middle of a callback;
        # whatever that callback raises then is part of the shutdown, not a bug.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
