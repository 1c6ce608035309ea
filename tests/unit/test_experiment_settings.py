"""Experiments run with the shipped defaults: no system test or bench sets a controller's gains.

A run may set its scene (``humanoid_sim.*``), its operator's intent and pace
(``tablis_sim.*``, the tracker's source, replay file and countdown), its probes
and a documented mode (``balance_assist.unknown_terrain``), never a controller
parameter through ``--set``: an experiment that passes only with gains its own
run sets has not passed. This reads every ``NODE.KEY=VALUE`` string of
tests/system/ and the benches and fails on a controller key that is not in
KNOWN below, and on a KNOWN entry that is gone (the list only shrinks).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SET = re.compile(r"^([a-z_]+)\.([a-z_][a-z0-9_.]*)=")
#: What a run may set (module doc): node -> allowed key prefixes ("" = every key).
RUN_SETTINGS = {
    "humanoid_sim": ("",),
    "tablis_sim": ("",),
    "operator_tracker": ("source", "replay_file", "tracker.countdown_s", "tracker.blend_s"),
    "boundary_prober": ("",),
    "balance_assist": ("unknown_terrain",),
}
#: Controller settings experiments still need (issue 20: to go, each with a default
#: or a documented mode that makes it unnecessary). (file, key) -> why it is set.
KNOWN = {
    ("src/tablis_teleop/benchmarks/bilateral_carry.py",
     "slave_stabilizer.stabilizer.hand_load_compensation"): "the walking carry",
    ("src/tablis_teleop/benchmarks/bilateral_carry.py",
     "balance_assist.balance.limbs_follow_com_highpass_hz"): "the walking carry",
    ("src/tablis_teleop/benchmarks/bilateral_contact.py",
     "tablis_controller.haptic_every"): "the contact bench's haptic rate",
    ("src/tablis_teleop/benchmarks/bilateral_contact.py",
     "tablis_controller.controller.slave.enabled"): "the flat-feedback variant",
    ("src/tablis_teleop/benchmarks/unknown_step.py",
     "balance_assist.balance.step_reach_max_m"): "the unknown-step traversal",
    ("src/tablis_teleop/benchmarks/unknown_step.py",
     "balance_assist.balance.swing_release_hysteresis_m"): "the unknown-step traversal",
    ("tests/system/test_bilateral_housework.py",
     "balance_assist.balance.step_reach_max_m"): "the house-work step",
    ("tests/system/test_bilateral_housework.py",
     "balance_assist.balance.swing_release_hysteresis_m"): "the house-work step",
}  # fmt: skip


def _set_strings(tree: ast.AST):
    """(line, text) of every string (or f-string's literal start) shaped NODE.KEY=..."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            yield node.lineno, node.value
        elif isinstance(node, ast.JoinedStr) and node.values:
            first = node.values[0]
            if isinstance(first, ast.Constant) and isinstance(first.value, str):
                yield node.lineno, first.value


def _controller_sets() -> dict[tuple[str, str], int]:
    files = [*(REPO / "tests" / "system").glob("*.py"),
             *(REPO / "src" / "tablis_teleop" / "benchmarks").glob("*.py"),
             REPO / "src" / "tablis_teleop" / "demo.py"]  # fmt: skip
    found: dict[tuple[str, str], int] = {}
    for path in sorted(files):
        for line, text in _set_strings(ast.parse(path.read_text(encoding="utf-8"))):
            match = SET.match(text)
            if match is None:
                continue
            node, key = match.groups()
            if any(key.startswith(p) for p in RUN_SETTINGS.get(node, ())):
                continue
            found.setdefault((str(path.relative_to(REPO)), f"{node}.{key}"), line)
    return found


def test_no_new_controller_setting_in_an_experiment():
    new = {k: line for k, line in _controller_sets().items() if k not in KNOWN}
    assert not new, "controller parameters set by an experiment (use the defaults): " + ", ".join(
        f"{f}:{line} {key}" for (f, key), line in sorted(new.items())
    )


def test_the_known_ones_are_still_there_or_taken_off_the_list():
    gone = sorted(set(KNOWN) - set(_controller_sets()))
    assert not gone, f"no longer set, take them off KNOWN: {gone}"


def test_the_scan_finds_a_controller_setting():
    tree = ast.parse(
        'SETS = ("balance_assist.balance.com_margin_m=0.03", f"humanoid_sim.scene={x}")'
    )
    texts = {text for _line, text in _set_strings(tree)}  # (an f-string's start comes twice)
    assert texts == {"balance_assist.balance.com_margin_m=0.03", "humanoid_sim.scene="}
    node, key = SET.match("balance_assist.balance.com_margin_m=0.03").groups()
    assert not any(key.startswith(p) for p in RUN_SETTINGS.get(node, ()))
