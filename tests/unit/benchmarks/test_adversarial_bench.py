"""teleop bench adversarial: one short seed end to end, and its argument check."""

import pytest

from tablis_teleop.benchmarks import adversarial


@pytest.mark.slow
def test_one_seed_runs_and_reports_no_fall(capsys):
    assert (
        adversarial.main(["--seeds", "1", "--first-seed", "7", "--duration", "7", "--jobs", "1"])
        == 0
    )
    out = capsys.readouterr().out
    assert "falls: 0 []" in out and "rejections not counted as they must be: 0 []" in out
    assert "tracker rejections over all seeds: future" in out


def test_a_run_shorter_than_the_countdown_is_refused():
    with pytest.raises(SystemExit) as exc:
        adversarial.main(["--duration", "5"])
    assert exc.value.code == 2
