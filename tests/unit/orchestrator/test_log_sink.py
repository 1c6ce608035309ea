"""LogSink: node lines on the terminal only with verbose, or when they matter; all in files."""

import io

from tablis_teleop.orchestrator.supervisor import LogSink, shown_without_verbose


def test_warnings_errors_and_summaries_are_shown_without_verbose():
    assert shown_without_verbose("[WARN] operator input lost: holding")
    assert shown_without_verbose("[ERROR] bad target")
    assert shown_without_verbose("[FATAL] gone")
    assert shown_without_verbose("[INFO] summary: sim 6.04 s in 38.7 s wall")
    assert not shown_without_verbose("[INFO] phase countdown")
    assert not shown_without_verbose("pybullet build time: Jan 29 2025")


def test_quiet_sink_filters_node_lines_but_never_orchestrator_ones(tmp_path):
    out = io.StringIO()
    sink = LogSink(tmp_path / "logs", out, verbose=False)
    sink.node_line("operator_tracker", "[INFO] phase countdown")
    sink.node_line("operator_tracker", "[WARN] stale sample")
    sink.info("graph ready")
    text = out.getvalue()
    assert "phase countdown" not in text
    assert "[operator_tracker] [WARN] stale sample" in text
    assert "[teleop]" in text and "graph ready" in text
    loud = io.StringIO()
    LogSink(tmp_path / "logs", loud, verbose=True).node_line("x", "[INFO] phase countdown")
    assert "phase countdown" in loud.getvalue()


def test_a_failed_node_log_tail_is_printed_when_quiet(tmp_path):
    out = io.StringIO()
    sink = LogSink(tmp_path / "logs", out, verbose=False)
    (tmp_path / "logs" / "ik_smoother.log").write_text(
        "".join(f"line {k}\n" for k in range(40)) + "ConfigError: robot 'x'\n"
    )
    sink.failed_tail("ik_smoother")
    lines = out.getvalue().splitlines()
    assert "last 15 lines of" in lines[0]
    assert lines[-1].endswith("ConfigError: robot 'x'") and lines[1].endswith("line 26")
    verbose = io.StringIO()
    LogSink(tmp_path / "logs", verbose, verbose=True).failed_tail("ik_smoother")
    assert verbose.getvalue() == ""  # its lines were on the terminal already
