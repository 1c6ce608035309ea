"""Every operator-side rejection names its source, key and value and says why (exact messages).

Bad samples, scenario files, recordings and settings must be fixable from
the error alone: ``source: key=value: reason`` for :class:`ConfigError`
(``ReplayFileError`` too), ``field=value: reason`` for :class:`InputRejected`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.operator.replay import (
    CSV_COLUMNS,
    ReplayConfig,
    ReplayFileError,
    load_csv,
    load_recording,
    write_csv,
)
from tablis_teleop.core.operator.sample import TRACKERS, OperatorSample
from tablis_teleop.core.operator.scenarios import (
    SCENARIO_DIR,
    SCENARIOS,
    SpiralComStepParams,
    StepInPlaceRisingParams,
    load_scenario_file,
    make_scenario,
    resolve_scenario_path,
)
from tablis_teleop.core.operator.source import make_source
from tablis_teleop.core.operator.tracker import TrackerConfig


def _poses() -> np.ndarray:
    poses = np.zeros((len(TRACKERS), 7))
    poses[:, 6] = 1.0
    poses[:, 2] = [1.6, 1.0, 1.0, 1.0, 0.0, 0.0]
    return poses


def _sample(t_s: float = 0.0, **rows: list[float]) -> OperatorSample:
    poses = _poses()
    for name, row in rows.items():
        poses[TRACKERS.index(name)] = row
    return OperatorSample(t_s, poses, 350.0, 350.0)


def _rejected(call: Callable[[], object]) -> InputRejected:
    with pytest.raises(InputRejected) as info:
        call()
    return info.value


def _config_error(call: Callable[[], object]) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        call()
    return info.value


def _fields(error: ConfigError) -> tuple[str, str, object, str]:
    return error.source, error.key, error.value, error.reason


# --------------------------------------------------------------------------- samples


def test_a_good_sample_validates_to_itself() -> None:
    sample = _sample()
    assert sample.validated() is sample


@pytest.mark.parametrize(
    ("sample", "text"),
    [
        (_sample(math.nan), "t_s=nan: non-finite time"),
        (
            _sample(head=[0.0, math.inf, 1.6, 0.0, 0.0, 0.0, 1.0]),
            "head.position=[0.0, inf, 1.6]: non-finite",
        ),
        (
            _sample(left_hand=[0.3, 0.2, 1.0, 0.0, math.nan, 0.0, 1.0]),
            "left_hand.orientation=[0.0, nan, 0.0, 1.0]: non-finite",
        ),
        (
            _sample(right_foot=[0.0, -0.1, 0.0, 0.0, 0.0, 0.0, 2.0]),
            "right_foot.orientation=[0.0, 0.0, 0.0, 2.0]: quaternion norm 2.000000",
        ),
        (
            # Two bad trackers: the first in TRACKERS order is named.
            _sample(
                waist=[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5],
                right_hand=[math.nan, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            ),
            "waist.orientation=[0.0, 0.0, 0.0, 0.5]: quaternion norm 0.500000",
        ),
        (
            OperatorSample(0.0, _poses(), -1.0, 350.0),
            "left_foot_force_n=-1.0: must be finite and >= 0",
        ),
        (
            OperatorSample(0.0, _poses(), 350.0, math.inf),
            "right_foot_force_n=inf: must be finite and >= 0",
        ),
    ],
)
def test_bad_sample_names_the_first_bad_value(sample: OperatorSample, text: str) -> None:
    assert str(_rejected(sample.validated)) == text


def test_zero_force_and_near_unit_quaternions_are_valid() -> None:
    # A lifted foot reads 0 N; a quaternion off unit length by 1e-9 is rounding.
    q = [0.0, 0.0, 0.0, 1.0 + 1e-9]
    sample = OperatorSample(0.0, _poses(), 0.0, 0.0)
    assert sample.validated() is sample
    assert _sample(head=[0.0, 0.0, 1.6, *q]).validated() is not None


# --------------------------------------------------------------------------- scenarios


def test_unknown_scenario_lists_the_known_ones() -> None:
    error = _config_error(lambda: make_scenario("moonwalk", source="x.yaml"))
    assert _fields(error) == (
        "x.yaml",
        "scenario",
        "moonwalk",
        f"unknown scenario (known: {sorted(SCENARIOS)})",
    )


def test_scenario_parameters_must_be_a_mapping() -> None:
    error = _config_error(lambda: make_scenario("standing_idle", [1, 2]))  # type: ignore[arg-type]
    assert _fields(error) == ("scenario", "parameters", [1, 2], "expected a mapping")


def test_scenario_parameter_coupling_is_checked() -> None:
    error = _config_error(lambda: StepInPlaceRisingParams(com_amplitude_m=0.2))
    assert _fields(error) == (
        "StepInPlaceRisingParams",
        "com_amplitude_m",
        0.2,
        "COM far outside the feet",
    )
    error = _config_error(lambda: SpiralComStepParams(weight_shift_s=9.0, step_at_s=8.0))
    assert _fields(error) == (
        "SpiralComStepParams",
        "weight_shift_s",
        9.0,
        "must not start before the spiral",
    )
    defaults = SpiralComStepParams()
    late = defaults.spiral_s - defaults.step_duration_s + 0.5
    error = _config_error(lambda: SpiralComStepParams(step_at_s=late))
    assert _fields(error) == (
        "SpiralComStepParams",
        "step_at_s",
        late,
        "the step must end within spiral_s",
    )


def test_scenario_coupling_limits_are_inclusive() -> None:
    body = StepInPlaceRisingParams().body
    StepInPlaceRisingParams(com_amplitude_m=body.foot_half_width_m + 0.049)
    defaults = SpiralComStepParams()
    SpiralComStepParams(weight_shift_s=defaults.step_at_s)
    SpiralComStepParams(step_at_s=defaults.spiral_s - defaults.step_duration_s)


def test_scenario_names_and_paths_resolve() -> None:
    assert resolve_scenario_path("walk_forward") == SCENARIO_DIR / "walk_forward.yaml"
    assert resolve_scenario_path("mine.yml") == Path("mine.yml")
    assert resolve_scenario_path("mine.yaml") == Path("mine.yaml")
    assert resolve_scenario_path("dir/mine") == Path("dir/mine")


def _scenario_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "case.yaml"
    path.write_text(text)
    return path


FILE_KEYS = ["description", "duration_s", "parameters", "params", "scenario"]


@pytest.mark.parametrize(
    ("text", "key", "value", "reason"),
    [
        ("- 1\n- 2\n", "<root>", [1, 2], "expected a mapping"),
        (
            "scenario: standing_idle\nspeed: 2\n",
            "speed",
            2,
            f"unknown key (known: {FILE_KEYS})",
        ),
        ("scenario: 5\n", "scenario", 5, "expected a generator name"),
        ("parameters: {}\n", "scenario", None, "expected a generator name"),
        ("scenario: standing_idle\nparameters: [1]\n", "parameters", [1], "expected a mapping"),
        ("scenario: standing_idle\nduration_s: 0\n", "duration_s", 0, "expected a number > 0"),
        (
            "scenario: standing_idle\nduration_s: true\n",
            "duration_s",
            True,
            "expected a number > 0",
        ),
        (
            "scenario: standing_idle\nduration_s: '5'\n",
            "duration_s",
            "5",
            "expected a number > 0",
        ),
        ("scenario: standing_idle\ndescription: 5\n", "description", 5, "expected a string"),
    ],
)
def test_bad_scenario_file_names_file_key_and_value(
    tmp_path: Path, text: str, key: str, value: object, reason: str
) -> None:
    path = _scenario_file(tmp_path, text)
    error = _config_error(lambda: load_scenario_file(path))
    assert _fields(error) == (str(path), key, value, reason)


def test_scenario_file_without_parameters_uses_defaults(tmp_path: Path) -> None:
    path = _scenario_file(tmp_path, "scenario: standing_idle\nparameters:\nduration_s: 3\n")
    spec = load_scenario_file(path)
    assert (spec.generator, dict(spec.parameters), spec.duration_s) == ("standing_idle", {}, 3.0)
    assert spec.description == "" and spec.name == "case"


def test_scenario_file_yaml_error_and_missing_file(tmp_path: Path) -> None:
    path = _scenario_file(tmp_path, "scenario: [standing_idle\n")
    error = _config_error(lambda: load_scenario_file(path))
    assert (error.source, error.key, error.value) == (str(path), "<yaml>", None)
    assert "\n" not in error.reason and error.reason
    missing = tmp_path / "nope.yaml"
    error = _config_error(lambda: load_scenario_file(missing))
    known = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
    assert _fields(error) == (
        str(missing),
        "<file>",
        str(missing),
        f"no such scenario file (config/scenarios has {known})",
    )
    error = _config_error(lambda: load_scenario_file(""))
    assert _fields(error) == ("parameters", "scenario", "", "no scenario given")


# --------------------------------------------------------------------------- sources


def test_unknown_source_kind_and_replay_without_file() -> None:
    error = _config_error(lambda: make_source("vive", source_name="op.yaml"))
    assert _fields(error) == (
        "op.yaml",
        "source",
        "vive",
        "not one of ['scenario', 'replay', 'tablis']",
    )
    error = _config_error(lambda: make_source("replay"))
    assert _fields(error) == ("parameters", "replay_file", "", "source replay needs a file")


def test_settings_coupling_errors() -> None:
    error = _config_error(lambda: TrackerConfig(lift_force_n=50.0, land_force_n=50.0))
    assert _fields(error) == (
        "TrackerConfig",
        "land_force_n",
        50.0,
        "must be > lift_force_n (hysteresis)",
    )
    error = _config_error(lambda: ReplayConfig(speed=0.0))
    assert _fields(error) == ("ReplayConfig", "speed", 0.0, "must be > 0")


# --------------------------------------------------------------------------- recordings


def _csv(tmp_path: Path, times: list[float]) -> Path:
    return write_csv(tmp_path / "rec.csv", [_sample(t) for t in times])


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _data_line(path: Path, index: int) -> int:
    """1-based line number of data row ``index`` (0-based) of a CSV written by write_csv."""
    lines = _lines(path)
    header = next(i for i, line in enumerate(lines) if line and not line.startswith("#"))
    return header + 2 + index


def test_csv_with_a_wrong_header_column(tmp_path: Path) -> None:
    path = _csv(tmp_path, [0.0, 0.01])
    header_no = _data_line(path, 0) - 1
    lines = _lines(path)
    lines[header_no - 1] = lines[header_no - 1].replace("head_y", "head_why")
    path.write_text("\n".join(lines) + "\n")
    error = _config_error(lambda: load_csv(path))
    assert isinstance(error, ReplayFileError) and error.line == header_no
    assert _fields(error) == (
        str(path),
        f"line {header_no}, header column 3",
        "head_why",
        f"expected 'head_y' (the header must be the {len(CSV_COLUMNS)} columns t_s, head_x, …, "
        "right_foot_force_n)",
    )


def test_csv_with_a_short_header(tmp_path: Path) -> None:
    path = tmp_path / "short.csv"
    path.write_text("t_s,head_x\n")
    error = _config_error(lambda: load_csv(path))
    assert (error.key, error.value) == ("line 1, header column 3", "<missing>")
    assert error.reason.startswith("expected 'head_y'")


def test_csv_with_a_long_header(tmp_path: Path) -> None:
    path = tmp_path / "long.csv"
    path.write_text(",".join([*CSV_COLUMNS, "extra"]) + "\n")
    error = _config_error(lambda: load_csv(path))
    assert (error.key, error.value) == (f"line 1, header column {len(CSV_COLUMNS) + 1}", "extra")
    assert error.reason.startswith("expected '<end of line>'")


def test_csv_row_errors_name_line_and_column(tmp_path: Path) -> None:
    path = _csv(tmp_path, [0.0, 0.01, 0.02])
    row = _data_line(path, 1)
    lines = _lines(path)
    good = lines[row - 1]

    def load_with(line: str) -> ConfigError:
        lines[row - 1] = line
        path.write_text("\n".join(lines) + "\n")
        return _config_error(lambda: load_csv(path))

    error = load_with(good + ",1.0")
    assert _fields(error) == (
        str(path),
        f"line {row}",
        (good + ",1.0")[:80],
        f"expected {len(CSV_COLUMNS)} values, got {len(CSV_COLUMNS) + 1}",
    )
    assert error.line == row
    fields = good.split(",")
    fields[2] = "abc"
    error = load_with(",".join(fields))
    assert _fields(error) == (str(path), f"line {row}, column head_y", "abc", "not a number")
    fields = good.split(",")
    fields[0] = "nan"
    error = load_with(",".join(fields))
    assert _fields(error) == (str(path), f"line {row}, column t_s", "nan", "time must be finite")


def test_csv_file_level_errors(tmp_path: Path) -> None:
    missing = tmp_path / "missing.csv"
    error = _config_error(lambda: load_csv(missing))
    assert _fields(error) == (str(missing), "<file>", str(missing), "no such file")
    empty = tmp_path / "empty.csv"
    empty.write_text("# only a comment\n\n")
    error = _config_error(lambda: load_csv(empty))
    assert _fields(error) == (str(empty), "line 1", None, "empty file: no header")
    header_only = tmp_path / "header.csv"
    header_only.write_text(",".join(CSV_COLUMNS) + "\n")
    error = _config_error(lambda: load_csv(header_only))
    assert _fields(error) == (str(header_only), "<data>", None, "no samples in the file")
    error = _config_error(lambda: load_recording(tmp_path / "rec.txt"))
    assert _fields(error) == (
        str(tmp_path / "rec.txt"),
        "<file>",
        ".txt",
        "expected a .csv or .mcap file or a bag directory",
    )


def test_load_settings_are_checked(tmp_path: Path) -> None:
    path = _csv(tmp_path, [0.0, 0.01])
    error = _config_error(lambda: load_csv(path, max_gap_s=0.0))
    assert _fields(error) == ("load_recording", "max_gap_s", 0.0, "must be > 0")
    error = _config_error(lambda: load_csv(path, on_clock_jump="ignore"))
    assert _fields(error) == (
        "load_recording",
        "on_clock_jump",
        "ignore",
        "not one of ['retime', 'error']",
    )


def test_clock_jumps_under_the_error_rule(tmp_path: Path) -> None:
    path = _csv(tmp_path, [0.0, 0.01, 0.005])
    error = _config_error(lambda: load_csv(path, on_clock_jump="error"))
    row = _data_line(path, 2)
    assert _fields(error) == (str(path), f"line {row}", 0.005, "clock went back by -0.005 s")
    assert error.line == row
    path = _csv(tmp_path, [0.0, 0.01, 2.51])
    error = _config_error(lambda: load_csv(path, max_gap_s=1.5, on_clock_jump="error"))
    assert _fields(error) == (
        str(path),
        f"line {row}",
        2.51,
        "clock jumped ahead (> max_gap_s 1.5 s) by +2.5 s",
    )


def _json_mcap(path: Path, payloads: list[bytes], schema: str = "tablis_teleop/OperatorSample",
               encoding: str = "json") -> Path:  # fmt: skip
    """An MCAP file with one channel of ``schema`` holding ``payloads`` as messages."""
    from mcap.writer import Writer

    with path.open("wb") as handle:
        writer = Writer(handle)
        writer.start()
        schema_id = writer.register_schema(schema, "jsonschema", b"{}")
        channel = writer.register_channel("/operator/tracker_samples", encoding, schema_id)
        for i, data in enumerate(payloads):
            writer.add_message(channel, log_time=i, publish_time=i, data=data)
        writer.finish()
    return path


def _good_item(t_s: float) -> dict[str, object]:
    pose = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    return {"t_s": t_s, **{name: pose for name in TRACKERS},
            "left_foot_force_n": 350.0, "right_foot_force_n": 350.0}  # fmt: skip


@pytest.mark.parametrize(
    ("record", "key", "value", "reason"),
    [
        ([1, 2], "<root>", "[1, 2]", "expected a JSON object"),
        (
            {**_good_item(0.02), "waist": [0.0] * 8},
            "waist",
            [0.0] * 8,
            "expected a list of 7 numbers [x, y, z, qx, qy, qz, qw]",
        ),
        (
            {**_good_item(0.02), "head": "up"},
            "head",
            "up",
            "expected a list of 7 numbers [x, y, z, qx, qy, qz, qw]",
        ),
        (
            {**_good_item(0.02), "left_hand": [0, 0, 1, 0, 0, "a", 1]},
            "left_hand",
            [0, 0, 1, 0, 0, "a", 1],
            "not numbers",
        ),
        ({**_good_item(0.02), "t_s": True}, "t_s", True, "expected a number"),
    ],
)
def test_bad_json_record_names_record_key_and_value(
    tmp_path: Path, record: object, key: str, value: object, reason: str
) -> None:
    import json

    path = _json_mcap(
        tmp_path / "bad.mcap", [json.dumps(_good_item(0.0)).encode(), json.dumps(record).encode()]
    )
    error = _config_error(lambda: load_recording(path))
    assert _fields(error) == (str(path), f"record 2, key {key}", value, reason)
    assert isinstance(error, ReplayFileError) and error.record == 2


def test_undecodable_json_and_wrong_encodings_name_the_record(tmp_path: Path) -> None:
    path = _json_mcap(tmp_path / "text.mcap", [b"{not json"])
    error = _config_error(lambda: load_recording(path))
    assert (error.key, error.value) == ("record 1", b"{not json")
    assert error.reason.startswith("bad JSON: ") and error.record == 1
    path = _json_mcap(
        tmp_path / "targets.mcap",
        [b"\x00\x01"],
        schema="tablis_interfaces/msg/WholeBodyTargets",
        encoding="json",
    )
    error = _config_error(lambda: load_recording(path))
    assert _fields(error) == (str(path), "record 1", "json", "WholeBodyTargets must be CDR encoded")
    assert error.record == 1


def test_a_truncated_mcap_names_the_next_record(tmp_path: Path) -> None:
    import json

    items = [json.dumps(_good_item(0.01 * i)).encode() for i in range(200)]
    data = _json_mcap(tmp_path / "full.mcap", items).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    error = _config_error(lambda: load_recording(cut))
    assert error.key == f"record {error.record}" and error.record is not None
    assert 1 <= error.record <= 200 and error.reason.startswith("unreadable MCAP (")


def test_written_mcap_declares_no_profile_and_this_library(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    from tablis_teleop.core.operator.replay import write_mcap

    path = write_mcap(tmp_path / "rec.mcap", [_sample(0.0), _sample(0.01)])
    with path.open("rb") as handle:
        header = make_reader(handle).get_header()
    assert (header.profile, header.library) == ("", "tablis_teleop")
