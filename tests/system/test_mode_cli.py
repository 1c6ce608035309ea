"""``teleop mode``: one SetTeleopMode call against a teleop_mode node in its own process.

The node starts in SYNC (``balance_node`` empty: nothing to forward to).
HOLD is accepted (exit 0, the answer printed), ESTOP → SYNC is refused by
the node's rules (exit 1 with its reason), an unknown mode is an argparse
error (exit 2), and without any node the command gives up after
``--timeout-s`` with a line saying what it waited for (exit 1).
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from system_helpers import run_teleop, teleop_env


@pytest.fixture
def mode_node():
    proc = subprocess.Popen(
        [sys.executable, "-m", "tablis_teleop.nodes.teleop_mode", "--ros-args",
         "-p", "balance_node:=''"],
        env=teleop_env(), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    yield proc
    proc.terminate()
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        # Seen once in a full run at load ~12: the node had not exited 30 s after SIGTERM
        # (cause not found; the orchestrator escalates to SIGKILL the same way).
        proc.kill()
        proc.wait(timeout=30)


def test_accepted_and_refused_requests_print_the_answer_and_set_the_exit_code(mode_node):
    held = run_teleop("mode", "HOLD", "--timeout-s", "60", timeout_s=120)
    assert held.returncode == 0, held.stdout + held.stderr
    assert "mode: HOLD sent (no clock heard): accepted=True" in held.stdout, held.stdout
    stopped = run_teleop("mode", "ESTOP", "--timeout-s", "60", timeout_s=120)
    assert stopped.returncode == 0, stopped.stdout + stopped.stderr
    refused = run_teleop("mode", "SYNC", "--timeout-s", "60", timeout_s=120)
    assert refused.returncode == 1, refused.stdout + refused.stderr
    assert "accepted=False" in refused.stdout and "go through HOLD or IDLE" in refused.stdout


def test_unknown_mode_and_no_service_are_clear_errors():
    unknown = run_teleop("mode", "FLY")
    assert unknown.returncode == 2 and "invalid choice: 'FLY'" in unknown.stderr, unknown.stderr
    alone = run_teleop("mode", "HOLD", "--timeout-s", "2", timeout_s=60)
    assert alone.returncode == 1, alone.stdout + alone.stderr
    assert "no /teleop/set_mode service within 2.0 s" in alone.stdout, alone.stdout
