"""The main job's delay part, shortened: exit 0 and the table printed."""

from __future__ import annotations

import pytest
from system_helpers import requires_root, run_teleop

pytestmark = [pytest.mark.slow, pytest.mark.netns, requires_root]


def test_demo_delay_part_prints_the_table():
    result = run_teleop("demo", "--graph", "delay_probe", "--link", "nominal", "--duration", "4",
                        timeout_s=300)  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr
    assert "Round-trip delay per segment" in result.stdout
    rows = [line for line in result.stdout.splitlines() if line.startswith("nominal ")]
    assert {row.split()[1] for row in rows} == {"master", "slave"}
    assert "delay_over_time.png" in result.stdout
