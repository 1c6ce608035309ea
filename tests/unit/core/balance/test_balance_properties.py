"""Property tests of the whole balance filter and the thesis Fig 3.4 scenario.

Invariants (``balance_invariants.check_run``), at every cycle after the first,
recomputed from the outputs: the extended DCM is inside the PSR by the DCM
margin (0.001 m), the CCM by the CCM margin (0.01 m) and the COM by the COM
margin (0.02 m), all with a tolerance of 1e-9 m; outputs finite with unit
quaternions; no sole corner below the floor; at most one foot off the floor;
a foot held for landing never rises; a foot in contact keeps XY and yaw.
"""

import numpy as np
from balance_invariants import check_run, run_stream
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tablis_teleop.benchmarks.balance import DT_S, Segment, fig3_4_samples, stream
from tablis_teleop.core.balance.assist import BalanceAssist, BalanceConfig
from tablis_teleop.core.balance.support_region import ConvexPolygon
from tablis_teleop.core.types import FootMode

segments = st.builds(
    Segment,
    kind=st.sampled_from(["square", "spiral", "jump", "both_lift"]),
    duration_s=st.floats(0.3, 1.5),
    amplitude_m=st.floats(0.0, 0.3),
    frequency_hz=st.floats(0.05, 4.0),
    foot_height_m=st.floats(0.0, 0.7),
    step_m=st.floats(-0.4, 0.4),
    seed=st.integers(0, 2**31 - 1),
)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    plan=st.lists(segments, min_size=1, max_size=3),
    feed_zmp=st.booleans(),
    measured=st.sampled_from([None, 0.0, 0.01]),
    dt_jitter=st.sampled_from([0.0, 0.3]),
    unknown_terrain=st.booleans(),
    seed=st.integers(0, 1000),
)
def test_random_operator_streams_keep_every_invariant(
    plan, feed_zmp, measured, dt_jitter, unknown_terrain, seed
):
    config = BalanceConfig(unknown_terrain_mode=unknown_terrain)
    assist = BalanceAssist(config)
    run = run_stream(assist, stream(plan), DT_S, feed_zmp, measured, dt_jitter, seed)
    check_run(config, run, rebuild_every=25, landing_speed_mps=0.1 if unknown_terrain else 0.4)
    assert run.states[-1].counters.infeasible == 0


@settings(max_examples=8, deadline=None)
@given(
    amplitude=st.floats(0.06, 0.12),
    frequency=st.floats(0.1, 1.5),
    height=st.floats(0.05, 0.3),
    step=st.floats(-0.2, 0.2),
)
def test_stepping_square_waves_step_at_low_frequency_and_stay_safe(
    amplitude, frequency, height, step
):
    config = BalanceConfig()
    run = run_stream(
        BalanceAssist(config),
        stream([Segment("square", 6.0, amplitude, frequency, height, step)]),
    )
    stats = check_run(config, run, rebuild_every=25)
    if frequency <= 0.3 and amplitude >= 0.085:
        assert stats["swing"] > 0  # real steps happen at low frequency (thesis Fig 3.13)


def test_fig3_4_spiral_com_while_the_right_foot_steps_forward():
    config = BalanceConfig()
    samples = fig3_4_samples()
    run = run_stream(BalanceAssist(config), samples)
    stats = check_run(config, run, rebuild_every=5)
    states, outputs = run.states, run.outputs
    # The right foot really stepped: it swung, moved 0.15 m forward and is down again.
    assert any(s.foot_modes[0] == FootMode.SWING for s in states)
    np.testing.assert_allclose(outputs[-1].right_foot.position_m, [0.15, -0.1, 0.0], atol=1e-6)
    # The PSR updated as it moved and grew.
    areas = [ConvexPolygon(s.psr_polygon_xy).area_m2 for s in states]
    assert len({round(a, 9) for a in areas}) > 50 and areas[-1] > areas[0] + 0.015
    # The limiter worked: the input spiral leaves the PSR, the modified COM does not follow it.
    assert stats["limited"] > 1000
    gap = max(np.linalg.norm(s.com_input_xy - s.com_m[:2]) for s in states)
    outside = max(ConvexPolygon(s.psr_polygon_xy).signed_distance(s.com_input_xy) for s in states)
    assert gap > 0.08 and outside > 0.05
    # DCM and CCM stay inside the PSR as it updates (also covered by check_run).
    assert min(s.dcm_margin_m for s in states[1:]) >= config.dcm_margin_m - 1e-9
    assert min(s.ccm_margin_m for s in states[1:]) >= config.ccm_margin_m - 1e-9
    assert states[-1].counters.output_guard_active == 0
