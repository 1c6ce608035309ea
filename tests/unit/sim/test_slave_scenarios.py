"""Issue 4 "must show", in one process without DDS (the nodes' core code): stand, sway, step, push.

Each test prints its numbers (``pytest -s``); ``teleop bench slave`` prints
the full table including the push-recovery thresholds.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.motions import MotionConfig, step_phases
from sim.scenarios import SlaveLoop, run_scenario, survives_push
from tablis_teleop.core.stabilizer.stabilizer import StabilizerConfig
from tablis_teleop.core.types import WholeBodyCommand

pytestmark = pytest.mark.slow

ON = StabilizerConfig()
OFF = StabilizerConfig(enabled=False)


@pytest.fixture(scope="module")
def loop():
    chain = SlaveLoop()
    yield chain
    chain.world.close()


def test_stands_60_s_with_the_zmp_inside_the_support(loop):
    loop.reset(ON)
    result = run_scenario(loop, 60.0, metrics_from_s=0.2, record_every=5)
    print(f"\nstand 60 s: fallen={result.fallen}, min ZMP margin {result.min_zmp_margin_m * 1e3:.1f} "
          f"mm, ZMP error rms {result.zmp_rms_error_m * 1e3:.1f} mm, RTF "
          f"{result.real_time_factor:.2f}, stabilizer p50/p99 {result.stabilizer_p50_ms:.3f}/"
          f"{result.stabilizer_p99_ms:.3f} ms")  # fmt: skip
    assert not result.fallen
    assert result.duration_s == pytest.approx(60.0)
    margins = result.trace["zmp_margin_m"][result.trace["t_s"] >= 0.2]
    assert len(margins) > 5000
    assert margins.min() > 0.03  # measured ZMP >= 3 cm inside the soles' hull, every sample


def test_lateral_com_sway_is_tracked_better_with_the_stabilizer(loop):
    motion = MotionConfig(name="sway", sway_amplitude_m=0.08, sway_frequency_hz=0.3)
    results = {}
    for name, config in (("on", ON), ("off", OFF)):
        loop.reset(config)
        results[name] = run_scenario(loop, 8.0, motion, metrics_from_s=0.5)
        r = results[name]
        print(f"\nsway ±0.08 m 0.3 Hz, stabilizer {name}: fallen={r.fallen}, ZMP error rms "
              f"{r.zmp_rms_error_m * 1e3:.1f} mm, max {r.zmp_max_error_m * 1e3:.1f} mm, min margin "
              f"{r.min_zmp_margin_m * 1e3:.1f} mm")  # fmt: skip
    on = results["on"]
    assert not on.fallen
    com_y = on.trace["com_true_m"][:, 1]
    assert com_y.max() > 0.06 and com_y.min() < -0.06  # the COM really sways
    assert on.zmp_rms_error_m < 0.015
    assert on.min_zmp_margin_m > 0.01
    assert on.zmp_rms_error_m < 0.7 * results["off"].zmp_rms_error_m


def test_a_single_step_with_a_slow_com_shift(loop):
    motion = MotionConfig(name="step", step_lift_m=0.05, step_length_m=0.10)
    end = step_phases(motion)["end"]
    loop.reset(ON)
    result = run_scenario(loop, end + 1.0, motion, metrics_from_s=0.5)
    lift = result.trace["left_foot_height_m"].max()
    landed = loop.world.frame_poses()["left_foot"].position_m
    print(f"\nstep: fallen={result.fallen}, swing foot up {lift * 1e3:.0f} mm, landed at "
          f"{np.round(landed, 4).tolist()}, min ZMP margin {result.min_zmp_margin_m * 1e3:.1f} mm, "
          f"ZMP error rms {result.zmp_rms_error_m * 1e3:.1f} mm")  # fmt: skip
    assert not result.fallen
    assert lift > 0.03
    np.testing.assert_allclose(landed[:2], [0.10, 0.085], atol=0.01)
    assert result.min_zmp_margin_m > 0.02


def test_lateral_push_at_the_pelvis(loop):
    assert survives_push(loop, 35.0, ON)
    assert survives_push(loop, 35.0, OFF)
    assert not survives_push(loop, 90.0, ON)  # and a fall is detected as one


def test_bad_commands_mid_motion_are_held_without_a_fall(loop):
    """Every 10th command is garbage (NaN / unknown joint): rejected, the last valid one held."""
    loop.reset(ON)
    counter = {"n": 0}

    def corrupt(command: WholeBodyCommand) -> WholeBodyCommand:
        counter["n"] += 1
        if counter["n"] % 20 == 0:
            return dataclasses.replace(command, positions_rad=command.positions_rad * np.nan)
        if counter["n"] % 20 == 10:
            return dataclasses.replace(command, joint_names=("bogus", *command.joint_names[1:]))
        return command

    motion = MotionConfig(name="sway")
    from sim.motions import make_motion

    fn = make_motion(motion)
    for _ in range(1500):
        loop.cycle(fn, command_filter=corrupt)
    assert loop.rejected_commands == 150
    assert not loop.world.fallen
