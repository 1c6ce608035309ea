import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.nodes.delay_prober import DelayProber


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
