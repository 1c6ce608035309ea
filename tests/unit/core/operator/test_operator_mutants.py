"""Behaviour the mutation run of ``core/operator`` showed the other tests leave unchecked.

Each test pins one documented behaviour that a surviving (or untested)
mutant changed (mutmut 3.10, sample of 150, seed 0); the mapping and the
equivalent mutants are in the mutation notes, not here.
"""

from __future__ import annotations

import numpy as np
from test_operator_replay import _assert_same, _samples
from test_operator_tracker_core import _run, _sample, _tracker

from tablis_teleop.core.operator.replay import ROS_TARGETS_SCHEMA_NAME, load_mcap, load_recording
from tablis_teleop.core.operator.sample import TRACKERS, quat_multiply
from tablis_teleop.core.operator.tracker import TrackerPhase
from tablis_teleop.orchestrator.graph import REPO_ROOT
from tablis_teleop.orchestrator.recorder import BagRecorder, project_typestore

#: WholeBodyTargets field of each tracker (the waist is the COM pose).
TARGET_FIELDS = {"head": "head", "waist": "com", "left_hand": "left_hand",
                 "right_hand": "right_hand", "left_foot": "left_foot",
                 "right_foot": "right_foot"}  # fmt: skip


def _targets_cdr(store, sample, seq: int) -> bytes:
    """A serialized WholeBodyTargets message carrying ``sample`` (types from ``interfaces/``)."""
    t = store.types
    point, quaternion = t["geometry_msgs/msg/Point"], t["geometry_msgs/msg/Quaternion"]
    sec, nanosec = divmod(round(sample.t_s * 1e9), 1_000_000_000)
    poses = {}
    for i, name in enumerate(TRACKERS):
        x, y, z, qx, qy, qz, qw = sample.poses[i].tolist()
        poses[TARGET_FIELDS[name]] = t["geometry_msgs/msg/Pose"](
            point(x, y, z), quaternion(qx, qy, qz, qw)
        )
    header = t["std_msgs/msg/Header"](t["builtin_interfaces/msg/Time"](sec, nanosec), "world")
    message = t[ROS_TARGETS_SCHEMA_NAME](
        header=header, trace=[], seq=seq, **poses,
        left_foot_force_n=sample.left_foot_force_n, right_foot_force_n=sample.right_foot_force_n,
        left_contact_intent=0, right_contact_intent=0, held_s=0.0,
    )  # fmt: skip
    return store.serialize_cdr(message, ROS_TARGETS_SCHEMA_NAME)


def test_a_recorded_targets_bag_loads_every_tracker_from_its_named_pose(tmp_path):
    """Module doc: WholeBodyTargets recordings load with com as the waist, other poses by name.

    The bag is written as a run records it (the project's recorder, rosbag2 + MCAP).
    """
    samples = _samples(n=20)
    store = project_typestore(REPO_ROOT / "interfaces/tablis_interfaces/msg")
    recorder = BagRecorder(tmp_path / "bag", store)
    assert recorder.add_topic("/operator/targets", ROS_TARGETS_SCHEMA_NAME)
    for seq, sample in enumerate(samples):
        data = _targets_cdr(store, sample, seq)
        recorder.write("/operator/targets", round(sample.t_s * 1e9), data)
    recorder.close()
    _assert_same(load_recording(tmp_path / "bag", topic="/operator/targets"), samples)
    _assert_same(load_mcap(next((tmp_path / "bag").glob("*.mcap"))), samples)


def test_quaternion_products_are_float64_whatever_the_input_precision():
    """quat_multiply returns the float64 ``Vec`` it is annotated with, for either operand."""
    a = np.array([0.1, -0.2, 0.3, 0.927])
    b = np.array([-0.5, 0.5, 0.5, 0.5])
    expected = quat_multiply(a, b)
    for left, right in ((a.astype(np.longdouble), b), (a, b.astype(np.longdouble)),
                        (a.astype(object), b), (a, b.astype(object))):  # fmt: skip
        product = quat_multiply(left, right)
        assert product.dtype == np.float64
        np.testing.assert_array_equal(product, expected)


def test_the_tracker_leaves_stamp_seq_and_trace_for_the_caller_in_every_phase():
    """TrackerOutput: the targets' ``stamp_ns``, ``seq`` and ``trace`` are 0, 0 and () to fill in."""
    tracker = _tracker(countdown_s=0.1)
    outs = [tracker.step(0.0, None)]  # waiting
    outs += _run(tracker, 0.002, 0.6, _sample)  # countdown, then sync
    assert {out.phase for out in outs} == {
        TrackerPhase.WAITING,
        TrackerPhase.COUNTDOWN,
        TrackerPhase.SYNC,
    }
    for out in outs:
        targets = out.targets
        assert (targets.stamp_ns, targets.seq, targets.trace) == (0, 0, ())
        assert type(targets.seq) is int and type(targets.stamp_ns) is int
