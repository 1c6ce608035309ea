"""Node parameters from config schemas: descriptors, start-up and live validation."""

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from sim.nodes.humanoid_sim import HumanoidSimNode
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.nodes.balance_assist import BalanceAssistNode
from tablis_teleop.nodes.delay_prober import DelayProber
from tablis_teleop.nodes.floor_height_detector import FloorHeightDetectorNode
from tablis_teleop.nodes.ik_smoother import IkSmootherNode
from tablis_teleop.nodes.operator_tracker import OperatorTrackerNode
from tablis_teleop.nodes.slave_stabilizer import SlaveStabilizerNode


def test_descriptors_carry_schema(ros):
    node = ros.add(DelayProber)
    desc = node.describe_parameter("probe_rate_hz")
    assert desc.type == ParameterType.PARAMETER_DOUBLE
    assert desc.floating_point_range[0].from_value == 1.0
    assert "probes per second" in desc.description
    assert node.describe_parameter("segments").type == ParameterType.PARAMETER_STRING_ARRAY


def test_bad_startup_value_names_node_and_key(ros):
    with pytest.raises(ConfigError) as err:
        ros.add(DelayProber, parameter_overrides=[Parameter("role", value="banana")])
    assert err.value.key == "role" and err.value.value == "banana"
    assert "delay_prober" in err.value.source


def test_out_of_range_startup_value_is_rejected(ros):
    with pytest.raises(ConfigError) as err:
        ros.add(DelayProber, parameter_overrides=[Parameter("probe_rate_hz", value=5000.0)])
    assert err.value.key == "probe_rate_hz"


def test_live_update_validated_with_reason(ros):
    node = ros.add(DelayProber)
    result = node.set_parameters([Parameter("segments", value=["a", "a"])])[0]
    assert not result.successful and "unique" in result.reason
    assert node.params.config.segments == ("master", "slave")
    result = node.set_parameters([Parameter("stats_period_s", value=2.0)])[0]
    assert result.successful
    assert node.params.config.stats_period_s == 2.0


SLAVE_CHAIN = (
    HumanoidSimNode,
    OperatorTrackerNode,
    BalanceAssistNode,
    IkSmootherNode,
    SlaveStabilizerNode,
    FloorHeightDetectorNode,
)


@pytest.mark.parametrize("factory", SLAVE_CHAIN, ids=lambda f: f.__name__)
def test_every_lockstep_stage_declares_the_lockstep_group(ros, factory):
    node = ros.add(factory)
    desc = node.describe_parameter("lockstep.deadlock_guard_s")
    assert desc.type == ParameterType.PARAMETER_DOUBLE
    assert desc.floating_point_range[0].from_value == 0.1
    assert "wall s" in desc.description
    assert node.get_parameter("lockstep.deadlock_guard_s").value == 60.0
    assert node.get_parameter("lockstep.link_mode").value == "none"
    # The wall-time fallbacks of the old protocol are gone (an override would be ignored).
    removed = ["command_timeout_s", "command_wait_s"]
    if factory is not HumanoidSimNode:  # the sim keeps its lockstep / realtime switch
        removed.append("mode")
    for name in removed:
        assert not node.has_parameter(name), name


@pytest.mark.parametrize("factory", SLAVE_CHAIN, ids=lambda f: f.__name__)
def test_a_bad_lockstep_value_names_the_key(ros, factory):
    with pytest.raises(ConfigError) as err:
        ros.add(factory, parameter_overrides=[Parameter("lockstep.deadlock_guard_s", value=0.0)])
    assert err.value.key == "lockstep.deadlock_guard_s"
    with pytest.raises(ConfigError) as err:
        ros.add(factory, parameter_overrides=[Parameter("lockstep.link_mode", value="udp")])
    assert err.value.key == "lockstep.link_mode"
