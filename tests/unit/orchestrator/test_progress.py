"""Run progress: sim time done of the duration, RTF, ETA; a plain line per period when piped."""

import io

import pytest

from tablis_teleop.orchestrator.progress import RunProgress, describe, eta_s


def test_eta_is_the_time_left_at_the_rate_so_far():
    assert eta_s(2.0, 6.0, 10.0) == pytest.approx(20.0)  # 0.2 sim s per wall s, 4 s left
    assert eta_s(7.0, 6.0, 10.0) == 0.0
    assert eta_s(0.0, 6.0, 10.0) is None


def test_lockstep_status_has_rtf_and_eta_wall_runs_no_rtf():
    assert describe(1.5, 6.0, 10.0, "sim") == "sim 1.5 / 6 s, RTF 0.15, ETA 30 s"
    assert describe(0.0, 6.0, 0.0, "sim") == "sim 0.0 / 6 s, RTF 0.00, ETA ?"
    assert describe(2.0, None, 4.0, "sim") == "sim 2.0 s, RTF 0.50"
    assert describe(2.0, 3.0, 2.0, "wall") == "wall 2.0 / 3 s, ETA 1 s"


def test_piped_output_gets_one_plain_line_per_period():
    progress = RunProgress(io.StringIO(), 6.0, "sim", plain_period_s=10.0)
    lines = [progress.update(done_s, wall_s) for done_s, wall_s in
             [(0.1, 1.0), (1.0, 9.9), (1.2, 10.0), (1.5, 15.0), (2.9, 20.5)]]  # fmt: skip
    assert lines == [None, None, "sim 1.2 / 6 s, RTF 0.12, ETA 40 s", None,
                     "sim 2.9 / 6 s, RTF 0.14, ETA 22 s"]  # fmt: skip
    assert progress.print("a log line") is False  # no bar: the caller prints it


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_on_a_terminal_a_bar_shows_the_status_and_log_lines_go_above_it():
    stream = _Tty()
    progress = RunProgress(stream, 6.0, "sim")
    assert progress.update(3.0, 20.0) is None  # the bar shows it
    assert progress.print("[humanoid_sim] [WARN] something") is True
    progress.stop()
    text = stream.getvalue()
    assert "[humanoid_sim] [WARN] something" in text
    assert "sim 3.0 / 6 s, RTF 0.15, ETA 20 s" in text
