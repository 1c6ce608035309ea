"""run_node's cProfile hook: TABLIS_PROFILE_DIR gives a stats file per node, else nothing."""

from __future__ import annotations

import pstats

from tablis_teleop.nodes import base


def test_the_profile_goes_to_the_named_directory_only_when_asked(tmp_path, monkeypatch):
    monkeypatch.delenv(base.PROFILE_DIR_ENV, raising=False)
    with base._profiled("quiet_node"):
        sum(range(1000))
    assert not list(tmp_path.iterdir())
    out = tmp_path / "profiles"
    monkeypatch.setenv(base.PROFILE_DIR_ENV, str(out))
    with base._profiled("busy_node"):
        sorted(range(1000), key=lambda k: -k)
    stats = pstats.Stats(str(out / "busy_node.pstats"))
    assert any(name == "<lambda>" for (_file, _line, name) in stats.stats)
