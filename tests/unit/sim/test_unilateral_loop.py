"""The one-process unilateral chain runs the nodes' cores in the graph's order."""

import numpy as np
import pytest

from sim.unilateral import UnilateralLoop
from tablis_teleop.benchmarks.ablation import analyse


def test_short_stepping_run_is_finite_and_standing():
    loop = UnilateralLoop("step_in_place_rising", limit_mode="dcm_ccm_lpf")
    trace = loop.run(3.0)
    assert trace.fall_time_s is None
    assert len(trace.t_s) == 1500  # 2 ms cycles
    assert np.isfinite(np.asarray(trace.foot_fz_n)).all()
    # Both soles carry the robot's weight while the operator stands still.
    total = np.asarray(trace.foot_fz_n)[-100:].sum(axis=1)
    assert np.allclose(total, 885.6, rtol=0.1)
    result = analyse("dcm_ccm_lpf", loop, trace)
    assert result["fell"] is False and result["steps"] == 0  # countdown: nothing moves yet


@pytest.mark.timeout(300)
def test_assisted_stepping_in_place_steps_without_falling():
    """Fig 3.11-3.13, first 16 s (0.1-0.25 Hz) of the dcm_ccm_lpf sweep in lockstep sim."""
    loop = UnilateralLoop("step_in_place_rising", limit_mode="dcm_ccm_lpf")
    loop.internals = True
    trace = loop.run(16.0)
    result = analyse("dcm_ccm_lpf", loop, trace)
    assert result["fell"] is False
    assert result["steps"] >= 1  # the assist lifts a foot and the sim sees it > 2 cm up
    # Assist internals: the measured ZMP is in the assist's world (the stabilizer's), and
    # the commanded ZMP after IK/smoother stays within 0.1 m of the feet's outer edges
    # (regression: hands jumping with the operator's torso made it swing 0.3 m out).
    zmp_ref = np.asarray(trace.zmp_ref_y_m)
    assert np.abs(zmp_ref).max() < 0.15 + 0.1
    assert np.isfinite(np.asarray(trace.extended_dcm_y_m)).all()
