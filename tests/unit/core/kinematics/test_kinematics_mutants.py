"""Behaviour the mutation run of ``core/kinematics`` showed the other tests leave unchecked.

Each test pins one documented behaviour that a surviving mutant changed
(mutmut 3.10, sample of 150, seed 0); the mapping and the equivalent
mutants are in the mutation notes, not here. All tests use the module-scoped
Talos model of ``conftest.py`` and at most a few IK iterations.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.pipeline import IkSmootherPipeline
from tablis_teleop.core.kinematics.robot_model import RobotModel
from tablis_teleop.core.kinematics.whole_body_ik import IkConfig, IkTargets, WholeBodyIK
from tablis_teleop.core.kinematics.zmp_reference import ButterworthLowPass, LowPassConfig

DT = 0.002


def _com_moved(ik: WholeBodyIK, q: np.ndarray) -> IkTargets:
    """Targets satisfied at ``q`` except the COM, moved 1 cm forward and down."""
    at_q = ik.targets_at(q)
    com_m = at_q.com_position_m + np.array([0.01, 0.0, -0.01])
    return dataclasses.replace(at_q, com_position_m=com_m)


# ------------------------------------------------------------------ pipeline
def test_a_zero_period_is_rejected_before_the_targets_are_looked_at(talos: RobotModel) -> None:
    """``dt <= 0`` is the caller's bug: it is reported as such, not hidden behind bad targets."""
    pipeline = IkSmootherPipeline(talos)
    good = pipeline.ik.targets_at(talos.q_initial)
    bad = dataclasses.replace(good, com_position_m=np.array([math.nan, 0.0, 0.9]))
    with pytest.raises(ValueError, match=r"^dt must be > 0, got 0\.0$") as err:
        pipeline.step(bad, 0.0)
    assert not isinstance(err.value, InputRejected)
    np.testing.assert_array_equal(pipeline.q, talos.q_initial)


# ------------------------------------------------------------------ solver
def test_a_residual_exactly_at_the_tolerance_counts_as_converged(talos: RobotModel) -> None:
    """IkResult.converged means every residual is *within* tolerance, the bound included."""
    q0 = talos.q_initial
    targets = _com_moved(WholeBodyIK(talos), q0)
    first = WholeBodyIK(talos).solve(q0, targets)
    tasks = [r for name, r in first.residuals.items() if name != "joint_reference"]
    position_m = max(r.position_m for r in tasks)
    rotation_rad = max(r.rotation_rad for r in tasks)
    assert position_m > 0.0 and rotation_rad > 0.0 and not first.converged
    # Same solve (tolerances do not change the steps), tolerances set to the residuals it leaves.
    at_bound = IkConfig(position_tolerance_m=position_m, rotation_tolerance_rad=rotation_rad)
    assert WholeBodyIK(talos, at_bound).solve(q0, targets).converged
    just_below = dataclasses.replace(at_bound, position_tolerance_m=math.nextafter(position_m, 0))
    assert not WholeBodyIK(talos, just_below).solve(q0, targets).converged


def test_error_and_jacobian_take_any_real_configuration_array_like_solve(
    talos: RobotModel,
) -> None:
    """The diagnostic helper converts ``q`` to float64 as ``solve`` does (long double, object)."""
    ik = WholeBodyIK(talos)
    q0 = talos.q_initial
    targets = _com_moved(ik, q0)
    err0, w0, jac0 = ik.error_and_jacobian(q0, targets)
    for q in (q0.astype(np.longdouble), q0.astype(object)):
        err, w, jac = ik.error_and_jacobian(q, targets)
        np.testing.assert_array_equal(err, err0)
        np.testing.assert_array_equal(w, w0)
        np.testing.assert_array_equal(jac, jac0)
    # solve accepts the same inputs.
    np.testing.assert_array_equal(ik.solve(q0.astype(object), targets).q, ik.solve(q0, targets).q)


# ------------------------------------------------------------------ target validation
def test_valid_targets_are_checked_in_one_batch_and_walked_only_on_failure(
    talos: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """IkTargets.validate (run every cycle) names a culprit field by field only when needed.

    The only observable effect of the batch check is its cost, so this spies on the
    private per-field walk (``IkTargets._validate_one_by_one``).
    """
    walks = []
    walk = IkTargets._validate_one_by_one
    monkeypatch.setattr(
        IkTargets, "_validate_one_by_one", lambda self: (walks.append(1), walk(self))[1]
    )
    full = WholeBodyIK(talos).targets_at(talos.q_initial)
    com_only = IkTargets(full.com_position_m, None, None, None, None)
    for targets in (full, com_only):
        targets.validate()
    assert walks == []
    bent = full.left_hand.rotation * 1.01
    bad = dataclasses.replace(full, left_hand=dataclasses.replace(full.left_hand, rotation=bent))
    with pytest.raises(InputRejected) as err:
        bad.validate()
    assert err.value.field == "left_hand.orientation" and walks == [1]


@pytest.mark.parametrize("dt", [0.0, -0.002, math.nan])
def test_the_acceleration_filter_rejects_a_bad_period_saying_what_it_got(dt: float) -> None:
    """ButterworthLowPass.step: a non-positive or NaN dt is a ValueError that names dt and its value."""
    with pytest.raises(ValueError, match=r"dt must be > 0, got") as err:
        ButterworthLowPass(LowPassConfig(5.0, 2)).step(np.zeros(3), dt)
    assert str(dt) in str(err.value)
