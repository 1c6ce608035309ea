"""Unknown step (thesis 6.3, Fig 6.6-6.7): the left foot is scripted onto a 0.07 m step.

The slave chain of :class:`sim.scenarios.SlaveLoop` (IK/smoother, guard,
stabilizer, PyBullet) runs a single step onto the ``unknown_step`` scene;
the floor-height detector sees only what the robot measures (encoders, IMU,
foot forces). The step is placed with ``step_x_m`` so that a 0.25 m step puts
the whole left sole on it. The thesis measured about 0.1 m for 0.07 m (its
step deflected); ours is rigid, so the detection must be within 1 cm.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.motions import _blend
from sim.scenarios import SlaveLoop
from sim.world import WorldConfig
from tablis_teleop.core.kinematics.whole_body_ik import FrameTarget
from tablis_teleop.core.perception.floor_height import FloorHeightDetector

STEP_HEIGHT_M = 0.07
STEP_X_M = 0.38  # step 0.5 m deep: front edge at x = 0.13, 2.5 cm in front of the toes
STEP_LENGTH_M = 0.25  # left sole then spans x = 0.145 .. 0.355, all on the step
SWING_HEIGHT_M = 0.13
START_S, SHIFT_S, SWING_S = 0.5, 2.0, 1.0
PHASES = {
    "shift": START_S,
    "lift": START_S + SHIFT_S,
    "move": START_S + SHIFT_S + SWING_S,
    "lower": START_S + SHIFT_S + 2 * SWING_S,
    "load": START_S + SHIFT_S + 4 * SWING_S,
}
END_S = PHASES["load"] + 1.7  # the COM part-way back to the middle: the left foot loaded


def step_onto(t: float, initial):
    """COM over the right foot, left foot up, forward, down onto the step, COM back."""
    left0, right, com0 = (initial.left_foot.position_m, initial.right_foot.position_m,
                          initial.com_position_m)  # fmt: skip
    z = (SWING_HEIGHT_M * _blend(t, PHASES["lift"], SWING_S)
         + (STEP_HEIGHT_M - SWING_HEIGHT_M) * _blend(t, PHASES["lower"], SWING_S))  # fmt: skip
    left = left0 + np.array([STEP_LENGTH_M * _blend(t, PHASES["move"], SWING_S), 0.0, z])
    over_right = np.array([com0[0], right[1], com0[2]])
    middle = np.array([0.5 * (left[0] + right[0]) + com0[0] - 0.5 * (left0[0] + right[0]),
                       0.5 * (left[1] + right[1]), com0[2]])  # fmt: skip
    com = com0 + _blend(t, PHASES["shift"], SHIFT_S) * (over_right - com0)
    com = com + _blend(t, PHASES["load"], SHIFT_S) * (middle - com)
    return dataclasses.replace(initial, com_position_m=com,
                               left_foot=FrameTarget(left, initial.left_foot.rotation))  # fmt: skip


def lowest_corner_z(robot, sole_pose) -> float:
    """Ground truth: world z of the lowest corner of the left sole polygon."""
    rotation = Rotation.from_quat(sole_pose.quaternion_xyzw).as_matrix()
    corners = robot.sole_polygons_m["left_foot"]
    return float(np.min(corners @ rotation[2, :2] + sole_pose.position_m[2]))


@pytest.fixture(scope="module")
def run():
    loop = SlaveLoop(WorldConfig(robot="talos", scene="unknown_step",
                                 scene_parameters=(f"step_x_m={STEP_X_M}",)))  # fmt: skip
    detector = FloorHeightDetector(loop.robot)
    world = loop.world
    first_detection = None
    while world.t_s < END_S and not world.fallen:
        s = world.sensors()
        fz = np.array([s.left_foot.force_local_n[2], s.right_foot.force_local_n[2]])
        before = detector.latches[0].detections
        estimate = detector.step(s.joint_names, s.positions_rad, s.imu.orientation_xyzw, fz,
                                 loop.dt)  # fmt: skip
        if world.t_s > PHASES["lower"] and detector.latches[0].detections > before:
            true_z = lowest_corner_z(loop.robot, world.frame_poses()["left_foot"])
            first_detection = first_detection or (world.t_s, estimate.floor_height_m[0], true_z)
        loop.cycle(step_onto)
    yield loop, detector, first_detection
    world.close()


def test_the_step_is_where_the_scene_parameter_puts_it(run):
    loop, _, _ = run
    position = loop.world.object_pose("step").position_m
    np.testing.assert_allclose(position, [STEP_X_M, 0.0, 0.5 * STEP_HEIGHT_M], atol=1e-9)


def test_the_detected_floor_is_the_top_of_the_step(run):
    loop, detector, first = run
    assert not loop.world.fallen
    assert first is not None, "the left foot never loaded the step"
    t_s, detected_m, true_sole_m = first
    print(
        f"first detection at t = {t_s:.3f} s: {detected_m:.4f} m (lowest sole corner truly at "
        f"{true_sole_m:.4f} m); latched at the end: {detector.last.floor_height_m[0]:.4f} m"
    )
    assert detected_m == pytest.approx(true_sole_m, abs=0.003)  # estimate vs ground truth
    assert detected_m == pytest.approx(STEP_HEIGHT_M, abs=0.01)
    final = detector.last
    assert final.detected[0] and final.loaded[0]
    assert final.floor_height_m[0] == pytest.approx(STEP_HEIGHT_M, abs=0.01)
    assert final.floor_height_m[1] == pytest.approx(0.0, abs=0.01)  # the right foot stayed down
    assert np.all(np.isfinite(final.sole_z_m))
