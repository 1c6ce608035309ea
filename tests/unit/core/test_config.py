from dataclasses import dataclass

import pytest

from tablis_teleop.core.config import config_from_mapping, param, require
from tablis_teleop.core.errors import ConfigError


@dataclass(frozen=True)
class Inner:
    gain: float = param(1.0, "a gain", lo=0.0, hi=10.0)


@dataclass(frozen=True)
class Outer:
    rate_hz: float = param(500.0, "loop rate", lo=1.0, hi=2000.0)
    mode: str = param("a", "mode", choices=("a", "b"))
    names: tuple[str, ...] = ("x",)
    inner: Inner = Inner()
    count: int = 1

    def __post_init__(self):
        require(self.count >= 0, "Outer", "count", self.count, "must be >= 0")


def test_builds_and_coerces():
    cfg = config_from_mapping(
        Outer, {"rate_hz": 100, "names": ["a", "b"], "inner": {"gain": 2}}, "f.yaml"
    )
    assert cfg == Outer(rate_hz=100.0, names=("a", "b"), inner=Inner(gain=2.0))


@pytest.mark.parametrize(
    ("mapping", "key", "reason"),
    [
        ({"rate": 1}, "rate", "unknown key"),
        ({"rate_hz": 0.5}, "rate_hz", "below the minimum"),
        ({"rate_hz": "fast"}, "rate_hz", "expected a number"),
        ({"rate_hz": float("nan")}, "rate_hz", "finite"),
        ({"mode": "c"}, "mode", "not one of"),
        ({"inner": {"gain": 11}}, "inner.gain", "above the maximum"),
        ({"inner": {"gian": 1}}, "inner.gian", "unknown key"),
        ({"count": -1}, "count", "must be >= 0"),
        ({"count": True}, "count", "expected an integer"),
    ],
)
def test_errors_name_file_key_value(mapping, key, reason):
    with pytest.raises(ConfigError) as err:
        config_from_mapping(Outer, mapping, "config/params/x.yaml")
    assert err.value.source == "config/params/x.yaml"
    assert err.value.key == key
    assert reason in err.value.reason
    assert "config/params/x.yaml" in str(err.value)


@dataclass(frozen=True)
class Pair:
    offset_m: tuple[float, float] = (0.0, 0.0)
    label: tuple[str, int] = ("a", 1)


def test_fixed_length_tuples_coerce_each_item_to_its_own_type():
    """tuple[float, float] and mixed tuple[str, int] fields: item i takes type i (was swapped)."""
    cfg = config_from_mapping(Pair, {"offset_m": [1, 2.5], "label": ["b", 3]}, "f.yaml")
    assert cfg == Pair(offset_m=(1.0, 2.5), label=("b", 3))
    assert isinstance(cfg.offset_m[0], float)
    with pytest.raises(ConfigError) as err:
        config_from_mapping(Pair, {"label": ["b", "three"]}, "f.yaml")
    assert err.value.key == "label[1]"
    with pytest.raises(ConfigError) as err:
        config_from_mapping(Pair, {"offset_m": [1.0]}, "f.yaml")
    assert err.value.key == "offset_m" and "expected 2 items" in err.value.reason


def test_a_yaml_key_given_twice_is_an_error_naming_it_and_its_line():
    from tablis_teleop.core.config import DuplicateKeyError, safe_load_unique

    assert safe_load_unique("a: 1\nb: {c: 2}\n") == {"a": 1, "b": {"c": 2}}
    with pytest.raises(DuplicateKeyError) as info:
        safe_load_unique("balance:\n  inset_m: 0.005\n  margin_m: 0.01\n  inset_m: 0.018\n")
    assert (info.value.key, info.value.line) == ("inset_m", 4)
    assert "given twice" in str(info.value)
