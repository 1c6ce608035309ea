"""Eq 5.1 composed: terms add up through Jᵀ, the command never exceeds the limit, bad input."""

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.tablis.model import load_tablis
from sim.tablis.scenario import joint_thermal
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics.controller import HapticController, HapticControllerConfig
from tablis_teleop.core.haptics.model import MasterModel
from tablis_teleop.core.types import LIMBS, FloorHeights, LimbWrench, LimbWrenches

TABLIS = load_tablis()
MASTER = TABLIS.master
DT = 1e-3


def _only(**enabled):
    c = HapticControllerConfig()
    names = ("gravity", "joint_limit", "refpos", "slave", "floor", "avoid", "horizon", "lock",
             "workspace")  # fmt: skip
    return dataclasses.replace(
        c, **{n: dataclasses.replace(getattr(c, n), enabled=enabled.get(n, False)) for n in names}
    )


def _wrenches(stamp_s, forces):
    limbs = {limb: LimbWrench(force_world_n=np.asarray(f, dtype=float))
             for limb, f in zip(LIMBS, forces, strict=True)}  # fmt: skip
    return LimbWrenches(stamp_ns=round(stamp_s * 1e9), **limbs)


def test_gravity_term_is_ratio_times_rnea_gravity():
    ctl = HapticController(MASTER, _only(gravity=True))
    q = MASTER.q_home_rad
    out = ctl.step(0.0, DT, q, np.zeros(27))
    g = pin.computeGeneralizedGravity(MASTER.model, MASTER.model.createData(), q)
    assert np.allclose(out.tau_total_nm, 0.9 * g)
    assert np.allclose(out.haptic.tau_gcomp_nm, 0.9 * g)
    assert np.allclose(out.haptic.tau_feedback_nm, 0.0)


def test_floor_reaction_maps_through_the_foot_jacobian():
    ctl = HapticController(MASTER, _only(floor=True))
    model, data = MASTER.model, MASTER.model.createData()
    q = MASTER.q_home_rad.copy()
    q[TABLIS.joint_names.index("left_knee_pitch")] -= 0.05  # extend: the pedal sinks into the floor
    out = ctl.step(0.0, DT, q, np.zeros(27))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    fid = model.getFrameId("left_pedal")
    depth = -data.oMf[fid].translation[2]
    assert depth > 0.005
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    wrench = np.array([0.0, 0.0, 5000.0 * depth, 0.0, 0.0, 0.0])
    assert np.allclose(out.tau_total_nm, jac.T @ wrench, atol=1e-9)
    left = out.haptic.limbs[LIMBS.index("left_foot")]
    assert left.f_react[2] == pytest.approx(5000.0 * depth)
    assert out.master.foot_contact[0] and out.master.floor_force_n[0] == pytest.approx(
        left.f_react[2]
    )


def test_total_is_the_sum_of_the_terms_when_within_limits():
    ctl = HapticController(MASTER)
    q = MASTER.q_home_rad + 0.02
    out = ctl.step(0.0, DT, q, np.full(27, 0.1))
    h = out.haptic
    total = h.tau_gcomp_nm + h.tau_jlimit_nm + h.tau_refpos_nm + h.tau_feedback_nm
    assert np.allclose(np.clip(total, -MASTER.tau_limit_nm, MASTER.tau_limit_nm), h.tau_total_nm)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(st.floats(-3.2, 3.2), min_size=27, max_size=27),
    st.lists(st.floats(-50.0, 50.0), min_size=27, max_size=27),
    st.lists(st.floats(-2800.0, 2800.0), min_size=12, max_size=12),
    st.floats(-0.5, 0.5),
)
def test_command_never_exceeds_the_joint_torque_limit(q, v, forces, floor_m):
    ctl = HapticController(MASTER, HapticControllerConfig(), joint_thermal(TABLIS))
    ctl.set_floor_heights(FloorHeights(0, floor_m, -floor_m, True, True))
    ctl.set_slave_wrenches(_wrenches(0.0, np.reshape(forces, (4, 3))))
    for k in range(3):
        out = ctl.step(k * DT, DT, np.asarray(q), np.asarray(v))
        assert np.all(np.abs(out.tau_total_nm) <= ctl.tau_limit_nm + 1e-12)
        assert np.all(np.abs(out.tau_total_nm) <= MASTER.tau_limit_nm)
        assert np.all(np.isfinite(out.tau_total_nm))


def test_derated_limit_is_respected_when_the_motors_are_hot():
    ctl = HapticController(MASTER, HapticControllerConfig(), joint_thermal(TABLIS))
    ctl._thermal.winding_c[:] = 100.0  # between the 80 degC cut-off and the 120 degC limit
    for k in range(12):  # the thermal model advances every 10 ms
        ctl.step(k * DT, DT, MASTER.q_home_rad, np.zeros(27))
    q = MASTER.q_home_rad.copy()
    q[TABLIS.joint_names.index("left_knee_pitch")] -= 0.4  # deep in the floor: large torques
    out = ctl.step(12 * DT, DT, q, np.zeros(27))
    knee = TABLIS.joint_names.index("left_knee_pitch")
    assert ctl.tau_limit_nm[knee] < 0.6 * MASTER.tau_continuous_nm[knee]
    assert abs(out.tau_total_nm[knee]) <= ctl.tau_limit_nm[knee] + 1e-9
    assert out.thermal is not None and out.thermal.winding_c.max() > 99.0


def test_bad_joint_state_is_rejected_and_the_fallback_is_gravity_only():
    ctl = HapticController(MASTER)
    good = ctl.step(0.0, DT, MASTER.q_home_rad, np.zeros(27))
    q = MASTER.q_home_rad.copy()
    q[3] = math.nan
    with pytest.raises(InputRejected):
        ctl.step(DT, DT, q, np.zeros(27))
    with pytest.raises(InputRejected):
        ctl.step(DT, DT, MASTER.q_home_rad[:20], np.zeros(20))
    with pytest.raises(InputRejected):
        ctl.step(DT, 0.0, MASTER.q_home_rad, np.zeros(27))
    assert np.allclose(ctl.fallback_torque(), good.haptic.tau_gcomp_nm)


def test_stale_slave_feedback_fades_out_of_the_command():
    ctl = HapticController(MASTER, _only(slave=True))
    push = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 300.0), (0.0, 0.0, 0.0)]
    norms = []
    for k in range(700):
        t = k * DT
        if t < 0.4:
            ctl.set_slave_wrenches(_wrenches(t, push))
        out = ctl.step(t, DT, MASTER.q_home_rad, np.zeros(27))
        norms.append(np.linalg.norm(out.haptic.tau_feedback_nm))
        if t > 0.46:
            assert out.haptic.feedback_stale
    norms = np.array(norms)
    assert norms[399] > 1.0 and norms[560:].max() == 0.0
    assert np.all(np.diff(norms[450:560]) <= 1e-9)  # fading, not jumping


def test_nan_wrenches_are_rejected_by_the_controller():
    ctl = HapticController(MASTER)
    with pytest.raises(InputRejected):
        ctl.set_slave_wrenches(_wrenches(0.0, [(math.nan, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0)]))


def test_master_model_validation():
    with pytest.raises(Exception, match="ee_frames"):
        MasterModel(MASTER.model, ("left_grip", "nope", "left_pedal", "right_pedal"),
                    MASTER.q_home_rad, MASTER.tau_limit_nm, MASTER.tau_continuous_nm)  # fmt: skip
    with pytest.raises(Exception, match="tau_limit_nm"):
        MasterModel(MASTER.model, MASTER.ee_frames, MASTER.q_home_rad, -MASTER.tau_limit_nm,
                    MASTER.tau_continuous_nm)  # fmt: skip


def test_dual_arm_mode_couples_the_grips_equal_and_opposite():
    # Task-oriented mode (thesis 6.4): on activation the grips' relative pose is frozen;
    # moving one grip away from it pulls both back with equal and opposite forces.
    ctl = HapticController(MASTER, _only())
    q = MASTER.q_home_rad.copy()
    zero = np.zeros(27)
    lh, rh = LIMBS.index("left_hand"), LIMBS.index("right_hand")
    out = ctl.step(0.0, DT, q, zero)
    assert np.allclose(out.haptic.limbs[lh].f_friction, 0.0)  # off: no coupling
    ctl.set_dual_arm(True)
    out = ctl.step(DT, DT, q, zero)  # freezes the current relative pose
    assert np.allclose(out.haptic.limbs[lh].f_friction, 0.0, atol=1e-9)
    q_moved = q.copy()
    q_moved[TABLIS.joint_names.index("left_elbow_pitch")] += 0.2  # the left grip moves away
    out = ctl.step(2 * DT, DT, q_moved, zero)
    f_left = out.haptic.limbs[lh].f_friction[:3]
    f_right = out.haptic.limbs[rh].f_friction[:3]
    assert np.linalg.norm(f_left) > 1.0
    assert np.allclose(f_left, -f_right, atol=1e-9)
    ctl.set_dual_arm(False)
    out = ctl.step(3 * DT, DT, q_moved, zero)
    assert np.allclose(out.haptic.limbs[lh].f_friction, 0.0)


def test_estop_drops_every_force_term_keeps_weight_limits_and_damps():
    ctl = HapticController(MASTER)
    q = MASTER.q_home_rad.copy()
    q[TABLIS.joint_names.index("left_knee_pitch")] -= 0.05  # the pedal sinks into the floor
    v = np.full(27, 0.2)
    ctl.set_slave_wrenches(_wrenches(0.0, [(0.0, 0.0, 30.0)] * 4), arrival_s=0.0)
    live = ctl.step(0.0, DT, q, v)
    assert np.abs(live.wrenches).max() > 1.0
    ctl.set_estop(True)
    stopped = ctl.step(DT, DT, q, v)
    assert np.abs(stopped.wrenches).max() == 0.0
    assert np.abs(stopped.haptic.tau_feedback_nm).max() == 0.0
    kd = ctl.config.estop.damping_ratio_s * MASTER.tau_continuous_nm
    np.testing.assert_allclose(stopped.haptic.tau_refpos_nm, -kd * v)
    np.testing.assert_allclose(stopped.haptic.tau_gcomp_nm, live.haptic.tau_gcomp_nm)
    h = stopped.haptic
    limit = MASTER.tau_limit_nm
    total = np.clip(h.tau_gcomp_nm + h.tau_jlimit_nm - kd * v, -limit, limit)
    np.testing.assert_allclose(stopped.tau_total_nm, total)
    ctl.set_estop(False)
    assert np.abs(ctl.step(2 * DT, DT, q, v).wrenches).max() > 1.0


@pytest.mark.parametrize("lock", [True, False])
def test_the_foot_lock_acts_in_double_stance_only_when_enabled(lock):
    ctl = HapticController(MASTER, _only(floor=True, lock=lock))
    q = MASTER.q_home_rad.copy()
    for side in ("left", "right"):  # both pedals pressed into the floor: double stance
        q[TABLIS.joint_names.index(f"{side}_knee_pitch")] -= 0.05
    ctl.step(0.0, DT, q, np.zeros(27))
    q[TABLIS.joint_names.index("left_hip_roll")] += 0.03  # the left foot slides sideways
    out = ctl.step(DT, DT, q, np.zeros(27))
    assert out.master.foot_contact == (True, True)
    left, right = (
        out.haptic.limbs[LIMBS.index(f)].f_friction[:3] for f in ("left_foot", "right_foot")
    )
    if lock:  # both feet are pulled back towards the offset they landed with
        assert left[1] < -10.0 and right[1] > 10.0, (left, right)
    else:
        np.testing.assert_array_equal(left, 0.0)
        np.testing.assert_array_equal(right, 0.0)
