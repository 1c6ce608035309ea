"""Floor-height latch: thresholds, hysteresis, the 2 s reset, bad input (thesis 6.3)."""

from __future__ import annotations

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.perception.floor_height import (
    FloorHeightConfig,
    FloorHeightDetector,
    FootFloorLatch,
)

DT = 0.002


def run(latch, fz_n, sole_z_m, duration_s):
    floor = latch.floor_height_m
    for _ in range(round(duration_s / DT)):
        floor = latch.step(fz_n, sole_z_m, DT)
    return floor


def lifted_latch(config=None):
    """A latch whose foot has just left the default floor."""
    latch = FootFloorLatch(config or FloorHeightConfig())
    latch.step(0.0, 0.05, DT)
    assert not latch.loaded
    return latch


def test_defaults_are_the_thesis_values():
    c = FloorHeightConfig()
    assert (c.detect_force_n, c.release_force_n, c.reset_hold_s) == (50.0, 30.0, 2.0)
    assert c.default_floor_height_m == 0.0


def test_release_must_be_below_detect():
    with pytest.raises(ConfigError) as info:
        FloorHeightConfig(detect_force_n=30.0, release_force_n=30.0)
    assert info.value.key == "release_force_n"


def test_detection_latches_the_sole_height_when_fz_exceeds_the_threshold():
    latch = lifted_latch()
    assert latch.step(50.0, 0.07, DT) == 0.0  # at the threshold: not above
    assert not latch.detected
    assert latch.step(50.1, 0.07, DT) == pytest.approx(0.07)
    assert latch.detected and latch.loaded and latch.detections == 1
    # Loaded: the height stays latched while the sole settles.
    assert run(latch, 400.0, 0.069, 1.0) == pytest.approx(0.07)


def test_hysteresis_between_the_thresholds():
    latch = lifted_latch()
    latch.step(60.0, 0.07, DT)
    # Down to 35 N (between 30 and 50): still loaded, no new latch when it rises again.
    assert run(latch, 35.0, 0.09, 0.5) == pytest.approx(0.07)
    assert latch.loaded
    assert run(latch, 60.0, 0.09, 0.1) == pytest.approx(0.07)
    assert latch.detections == 1
    # Unloaded below 30 N, then 45 N (below detect): no detection.
    latch.step(10.0, 0.09, DT)
    assert not latch.loaded
    assert run(latch, 45.0, 0.09, 0.5) == pytest.approx(0.07)
    assert latch.detections == 1 and not latch.loaded
    # Above 50 N again: a new detection at the new height.
    assert latch.step(55.0, 0.09, DT) == pytest.approx(0.09)
    assert latch.detections == 2


def test_reset_only_after_two_seconds_below_the_release_threshold():
    latch = lifted_latch()
    latch.step(100.0, 0.07, DT)
    latch.step(10.0, 0.1, DT)  # lifted: unloaded from here
    assert run(latch, 10.0, 0.1, 1.9) == pytest.approx(0.07)  # a swing keeps the step height
    assert latch.detected
    assert run(latch, 10.0, 0.1, 0.1) == 0.0  # 2 s below 30 N: back to the default floor
    assert not latch.detected


def test_a_force_between_the_thresholds_restarts_the_reset_timer():
    latch = lifted_latch()
    latch.step(100.0, 0.07, DT)
    run(latch, 10.0, 0.1, 1.5)
    latch.step(40.0, 0.1, DT)  # not below 30 N for this sample
    assert run(latch, 10.0, 0.1, 1.9) == pytest.approx(0.07)
    assert run(latch, 10.0, 0.1, 0.2) == 0.0


def test_the_thresholds_are_config():
    c = FloorHeightConfig(detect_force_n=200.0, release_force_n=100.0, reset_hold_s=0.5,
                          default_floor_height_m=-0.02)  # fmt: skip
    latch = lifted_latch(c)
    assert latch.step(150.0, 0.07, DT) == -0.02
    assert latch.step(201.0, 0.07, DT) == pytest.approx(0.07)
    latch.step(90.0, 0.07, DT)
    assert run(latch, 90.0, 0.07, 0.5) == -0.02


# --- the detector: estimate + latches ------------------------------------------------------
@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def posture(robot, left_knee_delta_rad=0.0):
    q = np.array(robot.q_initial[7:])
    if left_knee_delta_rad:
        for name, delta in (("leg_left_3_joint", -left_knee_delta_rad),
                            ("leg_left_4_joint", 2 * left_knee_delta_rad),
                            ("leg_left_5_joint", -left_knee_delta_rad)):  # fmt: skip
            q[robot.joint_index(name)] += delta
    return q


def step(detector, robot, q, fz, quat=(0.0, 0.0, 0.0, 1.0)):
    return detector.step(robot.joint_names, q, np.array(quat), np.array(fz, dtype=float), DT)


def test_detector_lifts_a_foot_and_latches_the_height_seen_from_the_stance_foot(robot):
    detector = FloorHeightDetector(robot)
    out = step(detector, robot, posture(robot), (400.0, 400.0))
    np.testing.assert_allclose(out.floor_height_m, 0.0, atol=1e-12)
    np.testing.assert_allclose(out.sole_z_m, 0.0, atol=1e-3)  # initial posture: soles at z = 0
    assert out.detected == (False, False)
    # Left foot lifted by bending its knee; the right foot stands on z = 0.
    bent = posture(robot, 0.3)
    out = step(detector, robot, bent, (0.0, 800.0))
    lift = float(out.sole_z_m[0])
    assert lift > 0.02 and abs(out.sole_z_m[1]) < 1e-3
    assert out.loaded == (False, True)
    out = step(detector, robot, bent, (60.0, 740.0))  # lands on something at that height
    assert out.detected == (True, False)
    assert out.floor_height_m[0] == pytest.approx(lift, abs=1e-9)
    assert out.floor_height_m[1] == 0.0


def test_detector_rejects_non_finite_input_counts_it_and_keeps_its_output(robot):
    detector = FloorHeightDetector(robot)
    good = step(detector, robot, posture(robot), (400.0, 400.0))
    bad_q = posture(robot)
    bad_q[3] = np.nan
    cases = [
        dict(q=bad_q, fz=(400.0, 400.0)),
        dict(q=posture(robot), fz=(np.nan, 400.0)),
        dict(q=posture(robot), fz=(np.inf, 400.0)),
        dict(q=posture(robot), fz=(400.0, 400.0), quat=(0.0, 0.0, 0.0, np.nan)),
        dict(q=posture(robot), fz=(400.0, 400.0), quat=(0.0, 0.0, 0.0, 2.0)),
        dict(q=posture(robot)[:-1], fz=(400.0, 400.0)),
    ]
    for n, case in enumerate(cases, start=1):
        with pytest.raises(InputRejected):
            step(detector, robot, **case)
        assert detector.rejected_inputs == n
        assert detector.last is good
        assert np.all(np.isfinite(detector.last.floor_height_m))
        assert np.all(np.isfinite(detector.last.sole_z_m))
    with pytest.raises(InputRejected) as info:
        detector.step(("nope",), np.zeros(1), np.array([0, 0, 0, 1.0]), np.zeros(2), DT)
    assert info.value.field == "joint_names"
    with pytest.raises(ValueError):
        detector.step(robot.joint_names, posture(robot), np.array([0, 0, 0, 1.0]), np.zeros(2), 0)


def test_detector_uses_the_imu_attitude(robot):
    """A pelvis pitched by the IMU changes the FK heights; a level sole stays level."""
    detector = FloorHeightDetector(robot)
    step(detector, robot, posture(robot), (400.0, 400.0))
    pitch = 0.2
    quat = (0.0, np.sin(pitch / 2), 0.0, np.cos(pitch / 2))
    tilted = detector.estimator.relative_sole_z(robot.joint_names, posture(robot), np.array(quat))
    level = detector.estimator.relative_sole_z(
        robot.joint_names, posture(robot), np.array([0.0, 0.0, 0.0, 1.0])
    )
    assert not np.allclose(tilted, level, atol=1e-3)
    # Both soles still at the same height (the rotation is about the y axis through the base).
    assert tilted[0] == pytest.approx(tilted[1], abs=1e-9)
