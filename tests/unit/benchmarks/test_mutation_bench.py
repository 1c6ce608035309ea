"""bench mutation: mutmut's output parsed, mutants located and sampled, the score table."""

from __future__ import annotations

import json
import tomllib

import pytest
import yaml

from tablis_teleop.benchmarks import mutation
from tablis_teleop.benchmarks.mutation import Mutant, PackageResult
from tablis_teleop.core.errors import ConfigError

TERMS = "tablis_teleop.core.haptics.terms"

# `mutmut results --all true` as mutmut 3.10 prints it.
RESULTS = f"""    {TERMS}.x_clip_norm__mutmut_1: killed
    {TERMS}.x_clip_norm__mutmut_2: survived
    {TERMS}.x_clip_torque__mutmut_1: no tests
    {TERMS}.x_clip_torque__mutmut_2: timeout
    tablis_teleop.core.haptics.controller.xǁHapticControllerǁstep__mutmut_7: segfault
"""

# `mutmut show NAME`: the original and the mutated function, diffed.
SHOW = f"""# {TERMS}.x_clip_norm__mutmut_2: survived
--- src/tablis_teleop/core/haptics/terms.py
+++ src/tablis_teleop/core/haptics/terms.py
@@ -1,4 +1,4 @@
 def clip_norm(v, limit):
     n = float(np.linalg.norm(v))
-    return v if n <= limit else v * (limit / n)
+    return v if n < limit else v * (limit / n)
"""


def test_results_and_show_output_parse_into_verdicts_and_a_one_line_mutation():
    verdicts = mutation.parse_results(RESULTS + "\n1.23 mutations/second\n")
    assert verdicts[f"{TERMS}.x_clip_norm__mutmut_2"] == "survived"
    assert verdicts["tablis_teleop.core.haptics.controller.xǁHapticControllerǁstep__mutmut_7"] == (
        "segfault"
    )
    assert len(verdicts) == 5
    assert mutation.parse_diff(SHOW) == (
        "return v if n <= limit else v * (limit / n) → return v if n < limit else v * (limit / n)"
    )
    assert mutation.parse_diff("") == ""


def test_a_mutant_name_maps_to_its_source_file():
    assert mutation.source_file(f"{TERMS}.x_clip_norm__mutmut_1") == (
        "src/tablis_teleop/core/haptics/terms.py"
    )
    assert mutation.source_file("tablis_teleop.core.haptics.xǁAǁf__mutmut_1") == (
        "src/tablis_teleop/core/haptics/__init__.py"
    )


def test_lines_and_names_come_from_the_meta_files(tmp_path):
    meta = tmp_path / "src/tablis_teleop/core/haptics/terms.py.meta"
    meta.parent.mkdir(parents=True)
    meta.write_text(
        json.dumps(
            {
                "exit_code_by_key": {f"{TERMS}.x_a__mutmut_2": 0, f"{TERMS}.x_a__mutmut_1": None},
                "source_span_by_key": {f"{TERMS}.x_a__mutmut_1": [29, 4, 29, 44]},
            }
        )
    )
    assert mutation.mutant_names(tmp_path, "haptics") == [
        f"{TERMS}.x_a__mutmut_1",
        f"{TERMS}.x_a__mutmut_2",
    ]
    assert mutation.mutant_lines(tmp_path, "src/tablis_teleop/core/haptics/terms.py") == {
        f"{TERMS}.x_a__mutmut_1": 29
    }
    assert mutation.mutant_lines(tmp_path, "src/nothing.py") == {}


def test_the_sample_is_seeded_bounded_and_all_when_zero():
    names = [f"m{i:03d}" for i in range(100)]
    a = mutation.sample(names, 10, seed=3)
    assert a == mutation.sample(names, 10, seed=3) == sorted(a)
    assert len(set(a)) == 10 and set(a) <= set(names)
    assert mutation.sample(names, 10, seed=4) != a
    assert mutation.sample(names, 0, seed=3) == names
    assert mutation.sample(names, 500, seed=3) == names


def test_scores_count_killed_and_timeouts_over_the_checked_mutants(tmp_path):
    statuses = ["killed", "killed", "timeout", "survived", "no tests", "segfault", "not checked"]
    statuses.append("equivalent")
    mutants = [
        Mutant(f"{TERMS}.x_f__mutmut_{i}", s, "src/tablis_teleop/core/haptics/terms.py", 40 - i)
        for i, s in enumerate(statuses)
    ]
    mutants[3].mutation = "a <= b → a < b"
    result = PackageResult("haptics", mutants, wall_s=90.0, sampled_from=2161)
    assert result.counts() == {
        "killed": 2,
        "survived": 1,
        "equivalent": 1,
        "no tests": 1,
        "timeout": 1,
        "other": 1,
        "not checked": 1,
    }
    assert result.score() == 50.0  # (2 + 1) / 6 checked and not equivalent
    lo, hi = result.score_interval()
    assert lo == pytest.approx(18.8, abs=0.1) and hi == pytest.approx(81.2, abs=0.1)  # Wilson
    assert [m.line for m in result.survivors()] == [37]
    assert [m.line for m in result.equivalents()] == [33]
    assert PackageResult("x", [Mutant("n", "not checked", "f")], 1.0, 1).score() is None
    row = mutation.table([result]).splitlines()[-1]
    assert row == "| haptics | 8 of 2161 | 2 | 1 | 1 | 1 | 1 | 1 | 1 | 50.0 | 19-81 | 1.5 |"
    text = mutation.survivors_text([result])
    assert "src/tablis_teleop/core/haptics/terms.py:37  a <= b → a < b  (x_f__mutmut_3)" in text
    mutation.write_summary(tmp_path, [result], ["--package", "haptics"])
    data = json.loads((tmp_path / "mutation.json").read_text())
    assert data["packages"][0]["score_percent"] == 50.0
    assert data["packages"][0]["counts"]["survived"] == 1
    assert "| haptics |" in (tmp_path / "mutation.md").read_text()


def test_the_work_copy_mutates_only_the_package_and_runs_its_tests():
    for package, tests in mutation.TESTS.items():
        config = tomllib.loads(mutation.mutmut_config(package))["tool"]
        assert config["mutmut"]["only_mutate"] == [f"src/tablis_teleop/core/{package}/*"]
        assert config["mutmut"]["pytest_add_cli_args_test_selection"] == list(tests)
        assert all((mutation.REPO_ROOT / t).exists() for t in tests)
        assert tests[0] == f"tests/unit/core/{package}"
        assert "wallclock" in " ".join(config["pytest"]["ini_options"]["markers"])
    compile(mutation._FAST_FIRST_PLUGIN, "mutation_fast_first.py", "exec")


def test_the_work_copy_is_made_outside_the_checkout_and_kept_with_reuse(tmp_path):
    work = tmp_path / "mutation-haptics"
    mutation.prepare_work_dir(work, "haptics")
    assert (work / "src/tablis_teleop/core/haptics/terms.py").exists()
    assert (work / "tests/unit/core/haptics").is_dir() and (work / "config").is_dir()
    assert (work / "interfaces/tablis_interfaces/msg/WholeBodyTargets.msg").exists()
    assert "core/haptics/*" in (work / "pyproject.toml").read_text()
    (work / "mutants").mkdir()
    (work / "mutants/mutmut-stats.json").write_text("{}")
    mutation.prepare_work_dir(work, "haptics", reuse=True)
    assert (work / "mutants/mutmut-stats.json").exists()
    mutation.prepare_work_dir(work, "haptics")
    assert not (work / "mutants").exists()
    assert not (mutation.REPO_ROOT / "mutants").exists()


def test_a_bad_jobs_count_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_:
        mutation.main(["--jobs", "0"])
    assert exit_.value.code == 2
    assert "--jobs must be at least 1" in capsys.readouterr().err


def _entry(package="haptics", **kw):
    entry = {"mutant": f"{TERMS}.x_f__mutmut_1", "mutation": "a <= b → a < b", "reason": "same"}
    return {package: [{**entry, **kw}]}


def test_a_listed_survivor_with_the_same_mutation_counts_equivalent_and_a_changed_one_does_not(
    tmp_path,
):
    path = tmp_path / "equivalents.yaml"
    path.write_text(yaml.safe_dump(_entry(reason="both branches give tol"), allow_unicode=True))
    listed = mutation.load_equivalents(path)
    assert listed == {f"{TERMS}.x_f__mutmut_1": ("a <= b → a < b", "both branches give tol")}
    same = Mutant(f"{TERMS}.x_f__mutmut_1", "survived", "f.py", 3, "a <= b → a < b")
    edited = Mutant(f"{TERMS}.x_f__mutmut_1", "survived", "f.py", 3, "a < b → a <= b")
    killed = Mutant(f"{TERMS}.x_f__mutmut_1", "killed", "f.py", 3)
    assert mutation.mark_equivalents([same, killed], listed) == []
    assert (same.status, same.reason) == ("equivalent", "both branches give tol")
    assert killed.status == "killed"
    notes = mutation.mark_equivalents([edited], listed)
    assert edited.status == "survived" and "x_f__mutmut_1" in notes[0] and "re-check" in notes[0]
    assert mutation.load_equivalents(tmp_path / "absent.yaml") == {}


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ([1, 2], "(top level)"),
        ({"nowhere": []}, "nowhere"),
        ({"haptics": {"a": 1}}, "haptics"),
        (_entry(reason=""), "haptics[0]"),
        ({"haptics": [{"mutant": "x"}]}, "haptics[0]"),
        (_entry(package="balance"), "balance[0].mutant"),
        ({"haptics": _entry()["haptics"] * 2}, "haptics[1].mutant"),
    ],
)
def test_a_bad_list_of_equivalents_names_file_key_and_value(tmp_path, data, key):
    path = tmp_path / "equivalents.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    with pytest.raises(ConfigError) as err:
        mutation.load_equivalents(path)
    assert err.value.source == str(path) and err.value.key == key


def test_the_checkouts_list_of_equivalents_loads_and_gives_a_reason_for_each():
    listed = mutation.load_equivalents()
    assert listed, "tests/unit/mutation_equivalents.yaml lists no mutant"
    for name, (change, reason) in listed.items():
        assert "__mutmut_" in name and " → " in change and len(reason) > 20, name
