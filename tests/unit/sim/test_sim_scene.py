"""Scene files: every shipped scene loads; bad scene files fail naming file and key."""

from __future__ import annotations

import textwrap

import pytest

from sim.scene import available_scenes, load_scene, parse_overrides
from tablis_teleop.core.errors import ConfigError


def test_the_shipped_scenes():
    assert set(available_scenes()) >= {
        "flat", "unknown_step", "table_carry", "chair_box", "contact_blocks",
    }  # fmt: skip
    carry = load_scene("table_carry")
    masses = {o.name: o.mass_kg for o in carry.objects if o.role == "carry"}
    assert masses == {"basket": 2.5, "pallet": 7.0, "truss": 6.5}
    blocks = load_scene("contact_blocks")
    assert blocks.object("soft_block").contact_stiffness_npm > 0.0
    assert blocks.object("hard_block").contact_stiffness_npm == 0.0


def test_step_height_is_a_parameter():
    default = load_scene("unknown_step").object("step")
    assert default.parts[0].size_m[2] == pytest.approx(0.07)
    assert default.base_position_m()[2] == pytest.approx(0.035)  # resting on the floor
    raised = load_scene("unknown_step", {"step_height_m": 0.12}).object("step")
    assert raised.parts[0].size_m[2] == pytest.approx(0.12)


def write(tmp_path, text):
    path = tmp_path / "scene.yaml"
    path.write_text(textwrap.dedent(text))
    return path


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("name: x\nobjects: [{name: a, parts: [{size_m: [1, 1, 1]}], colour: red}]\n",
         "objects[0].colour"),
        ("name: x\nobjects: [{name: a, parts: [{size_m: [1, 1, -1]}]}]\n", "objects[0].parts[0].size_m"),
        ("name: x\nobjects: [{name: a, parts: [{size_m: [1, 1]}]}]\n", "objects[0].parts[0].size_m"),
        ("name: x\nobjects: [{name: a, parts: [{size_m: $h}]}]\n", "objects[0].parts[0].size_m"),
        ("name: x\nobjects: [{name: a, mass_kg: -2, parts: [{size_m: [1, 1, 1]}]}]\n",
         "objects[0].mass_kg"),
        ("name: x\nparameters: {h: high}\n", "parameters.h"),
        ("name: x\nfloor: {friction: -1}\n", "floor.friction"),
        ("objects: []\n", "name"),
        ("name: [unclosed\n", "<file>"),
    ],
)  # fmt: skip
def test_bad_scene_files_name_file_and_key(tmp_path, text, key):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_scene(path)
    assert info.value.source == str(path)
    assert info.value.key == key


def test_unknown_scene_and_unknown_override():
    with pytest.raises(ConfigError, match="no such scene"):
        load_scene("no_such_scene")
    with pytest.raises(ConfigError) as info:
        load_scene("unknown_step", {"stair_height_m": 0.1})
    assert info.value.key == "parameters.stair_height_m"
    with pytest.raises(ConfigError):
        parse_overrides(["step_height_m"], "test")
    assert parse_overrides(["step_height_m=0.1"], "test") == {"step_height_m": 0.1}
