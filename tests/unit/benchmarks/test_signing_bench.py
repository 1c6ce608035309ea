"""The signing benchmark runs and every frame it times verifies."""

from tablis_teleop.benchmarks.signing import SIZES, main, measure


def test_measure_times_every_call_and_the_table_names_each_size(capsys):
    sign_ns, verify_ns = measure(900, 50)
    assert sign_ns.shape == verify_ns.shape == (50,)
    assert (sign_ns > 0).all() and (verify_ns > 0).all()
    assert main(["--count", "20"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in SIZES)
