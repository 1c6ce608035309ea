"""The one-process unilateral chain runs the nodes' cores in the graph's order."""

import numpy as np
import pytest

from sim.unilateral import UnilateralLoop
from tablis_teleop.benchmarks.ablation import analyse
from tablis_teleop.core.operator.scenarios import make_scenario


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


class _InputStops:
    """An operator source that goes silent at ``stop_s`` (a stopped master, a cut link)."""

    def __init__(self, source, stop_s: float) -> None:
        self.source, self.stop_s = source, stop_s

    def __getattr__(self, name):
        return getattr(self.source, name)

    def sample(self, t_s: float):
        return self.source.sample(t_s) if t_s < self.stop_s else None


@pytest.mark.timeout(300)
def test_input_lost_mid_swing_lands_the_foot_and_the_robot_stands():
    # Two steps in place from 6 s (no sway): the right foot is in the air 7.1-7.84 s,
    # 0.083 m at most. The operator's input stops mid-swing; the tracker's dropout
    # (0.1 s) holds its targets with both intents landed, and past the assist's input
    # timeout (0.5 s) it lands the robot's feet and centres the COM between them.
    scenario = make_scenario("walk_forward", {"sway_cycles": 0, "in_place_steps": 2, "steps": 0})
    loop = UnilateralLoop(scenario)
    loop.tracker_stage.source = _InputStops(loop.tracker_stage.source, stop_s=7.45)
    trace = loop.run(10.5)
    t = np.asarray(trace.t_s)
    feet_z = np.asarray(trace.foot_height_m)
    at_stop = int(np.searchsorted(t, 7.45))
    assert feet_z[at_stop, 1] > 0.04  # the right foot was up when the input stopped
    assert trace.fall_time_s is None
    assert (np.abs(feet_z[-250:]) < 0.005).all()  # the last 0.5 s: both feet down
    fz = np.asarray(trace.foot_fz_n)[-250:]
    weight_n = 885.6
    assert (fz > 0.2 * weight_n).all() and np.allclose(fz.sum(axis=1), weight_n, rtol=0.1)
