"""``teleop run --foxglove 0``: the printed URL serves the running graph's transforms."""

from __future__ import annotations

import re
import subprocess

import pytest
from foxglove_ws import FoxgloveClient, frame_transforms
from system_helpers import TELEOP, OutputReader, teleop_env

URL = re.compile(r"live view: (ws://127\.0\.0\.1:(\d+))")


@pytest.mark.timeout(600)
def test_unilateral_run_serves_transforms_at_the_printed_url():
    proc = subprocess.Popen(
        [
            str(TELEOP),
            "run",
            "--graph",
            "unilateral",
            "--duration",
            "2",
            "--foxglove",
            "0",
            "--readiness-timeout",
            "120",
        ],
        env=teleop_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        stdin=subprocess.DEVNULL,
    )
    client = None
    try:
        out = OutputReader(proc)
        out.wait_for("live view: ws://", timeout_s=180)
        match = next(m for m in map(URL.search, out.lines) if m)
        assert int(match.group(2)) > 0  # port 0 asked: a free one chosen and printed
        # The orchestrator prints the URL before the nodes start: the client retries.
        client = FoxgloveClient(match.group(1), ["/live/transforms"], connect_timeout_s=180)
        assert client.wait(lambda: client.messages.get("/live/transforms"), 240), out.text()
        frames = frame_transforms(client.messages["/live/transforms"][-1])
        sole = frames["slave/left_sole_link"]
        assert abs(sole[1] - 0.085) < 0.05 and abs(sole[2]) < 0.05, sole  # standing on the floor
        assert proc.wait(timeout=400) == 0, out.text()
    finally:
        if client is not None:
            client.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
