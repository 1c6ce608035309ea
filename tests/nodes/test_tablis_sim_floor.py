"""tablis_sim: the virtual operator's feet follow the master's floor heights in /master/state."""

import math

import numpy as np
from rclpy.parameter import Parameter
from tablis_interfaces.msg import MasterState, VirtualOperatorState

from sim.tablis.intents import LEFT_FOOT, RIGHT_FOOT
from sim.tablis.model import home_pose, load_tablis
from sim.tablis.nodes.tablis_sim import MASTER_STATE_TOPIC, OPERATOR_TOPIC, TablisSimNode
from tablis_teleop.conversions import from_msg, header
from tablis_teleop.nodes.base import STREAM_QOS

HOME_Z_M = home_pose(load_tablis()).position_m[[LEFT_FOOT, RIGHT_FOOT], 2]


def test_foot_targets_rise_with_the_master_floor_and_ignore_non_finite_heights(ros):
    node = ros.add(TablisSimNode, parameter_overrides=[
        Parameter("mode", value="realtime"), Parameter("intent", value="stand"),
        Parameter("operator_every", value=1), Parameter("floor_follow_rate_mps", value=0.5),
    ])  # fmt: skip
    master = ros.publisher(MasterState, MASTER_STATE_TOPIC, STREAM_QOS)
    operator = ros.collect(VirtualOperatorState, OPERATOR_TOPIC, STREAM_QOS)
    assert ros.spin_until(lambda: master.get_subscription_count() > 0, 3.0)

    sent = [0]

    def send(left_m, right_m, until):
        # Each MasterState has its own stamp, as the controller's (resent copies of one
        # are the same sample: taken once).
        sent[0] += 1
        msg = MasterState(left_floor_height_m=left_m, right_floor_height_m=right_m)
        msg.header = header(sent[0] * 2_000_000)
        for _ in range(50):  # best effort: resend until the node took it
            master.publish(msg)
            if ros.spin_until(until, 0.1):
                return True
        return False

    def there(foot, height_m):
        return lambda: abs(node.operator.floor_offset_m[foot] - height_m) < 1e-12

    assert send(0.07, 0.0, lambda: node._floor_m[0] == 0.07)
    assert ros.spin_until(there(0, 0.07), 5.0)
    assert node.operator.floor_offset_m[1] == 0.0

    # The intent poses (one message a step) went up by the floor height, not at once:
    # at 0.5 m/s, 0.5 mm per 1 ms step, ~140 steps on the way.
    def feet_z():
        poses = (from_msg(m).intent_poses[LEFT_FOOT:] for m in operator)
        return np.array([[p.position_m[2] for p in feet] for feet in poses]) - HOME_Z_M

    assert ros.spin_until(lambda: abs(feet_z()[-1, 0] - 0.07) < 1e-9, 3.0)
    z = feet_z()
    assert np.count_nonzero((z[:, 0] > 0.005) & (z[:, 0] < 0.065)) > 20
    np.testing.assert_allclose(z[:, 1], 0.0, atol=1e-12)
    # A non-finite height is ignored (counted, once per message although every step of
    # the sim reads the newest one); the other foot's height is used.
    assert send(math.nan, 0.02, lambda: node.floor_rejections.count >= 1)
    assert ros.spin_until(there(1, 0.02), 5.0)
    assert there(0, 0.07)() and node._floor_m[0] == 0.07
    assert node.floor_rejections.count == 1
