"""The one-process unilateral chain runs the nodes' cores in the graph's order."""

import numpy as np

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
