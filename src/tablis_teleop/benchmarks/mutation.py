"""Benchmark: mutation testing of the pure cores with mutmut (issue 23 item 2).

    ./bringup_scripts/teleop bench mutation [--package NAME ...] [--jobs 1]
        [--max-mutants N] [--seed 0] [--budget-min 25] [--work-root /tmp] [--out DIR]
        [--reuse]

For each package of ``core/`` (``balance``, ``kinematics``, ``stabilizer``,
``haptics``, ``operator``; ``--package`` to choose, repeatable) the source
tree, ``tests/unit``, ``config/`` and ``interfaces/`` are copied to ``WORK_ROOT/mutation-NAME/``
and mutmut runs there (it writes its ``mutants/`` tree beside that copy), so
the checkout is never touched; ``--reuse`` keeps an earlier copy with its
mutants and mutmut's test statistics (to test another sample without redoing
them). Only the package's files are mutated; the tests run are its unit tests
plus the other unit tests that exercise it (:data:`TESTS`), and mutmut runs
for each mutant only the tests that call the mutated function, fastest first,
stopping at the first failure.

Cost: mutmut writes every mutant first (2000-3000 per package, 1-4 min), then
runs the selected tests once to learn which test calls which function (the
tests' own time ×2-5 under mutmut, and the machine's load), then the
mutants, from a fraction of a second to the tests' whole time each: a whole
package takes hours on 2 cores. ``--max-mutants N`` tests a seeded random
sample of N mutants per package; ``--budget-min`` stops a package after that
many minutes of wall time (the mutants not reached are counted "not checked";
mutmut starts with the mutants whose tests are fastest, so a cut run is not a
fair sample: prefer ``--max-mutants``).

Survivors that no test can kill (the mutant behaves exactly as the code) are
listed with the reason in ``tests/unit/mutation_equivalents.yaml`` (name, the
mutation as printed here, reason); a survivor listed there with the same
mutation is counted "equivalent", not "survived". A listed name whose mutation
differs (the function was edited, mutmut numbers its mutants anew) stays
"survived" with a note to re-check it.

Prints one row per package (mutants, killed, survived, equivalent, no tests,
timeout, other, not checked, score = killed + timeout over the checked
mutants that are not equivalent, with its 95 % Wilson interval when a sample
stands for the package, wall time), then every surviving mutant as
``file:line  old → new`` and every equivalent one with its reason. ``--out
DIR`` writes ``mutation.json`` and ``mutation.md`` with the same. Not part of
the test command (too slow).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml
from scipy.stats import binomtest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.orchestrator.graph import REPO_ROOT

CORE = "src/tablis_teleop/core"

# Per package: its unit tests, then the light unit tests of other packages that
# call it (the sim and analysis tests also do, but take minutes per run).
TESTS: dict[str, tuple[str, ...]] = {
    "balance": ("tests/unit/core/balance",),
    "kinematics": (
        "tests/unit/core/kinematics",
        "tests/unit/core/haptics/test_dual_arm_coupling.py",
        "tests/unit/core/operator/test_operator_tracker_core.py",
        "tests/unit/core/perception/test_floor_height.py",
    ),
    "stabilizer": ("tests/unit/core/stabilizer", "tests/unit/test_slave_conversions.py"),
    "haptics": (
        "tests/unit/core/haptics",
        "tests/unit/core/operator/test_tablis_source.py",
        "tests/unit/test_conversions_master.py",
    ),
    "operator": ("tests/unit/core/operator",),
}

# mutmut's verdicts (``mutmut results --all true``) grouped into our columns.
KILLED = "killed"
SURVIVED = "survived"
EQUIVALENT = "equivalent"  # survived, and listed in EQUIVALENTS with this mutation
NO_TESTS = "no tests"
TIMEOUT = "timeout"
NOT_CHECKED = "not checked"
COLUMNS = (KILLED, SURVIVED, EQUIVALENT, NO_TESTS, TIMEOUT, "other", NOT_CHECKED)

EQUIVALENTS = REPO_ROOT / "tests/unit/mutation_equivalents.yaml"

# mutmut has no generate-only command: a run filtered on a name that matches no
# mutant writes the mutants and the test statistics, then stops (exit 1).
_GENERATE_ONLY = "tablis_teleop.mutation_bench_generate_only"

# pytest plugin for the copy: the tests of a mutant run fastest first (mutmut's
# recorded durations), so a killed mutant usually dies in its cheapest test.
_FAST_FIRST_PLUGIN = '''"""Run the selected tests fastest first (mutmut's recorded durations)."""

import json
from pathlib import Path

import pytest

_cache = {}


def _durations():
    path = Path("mutmut-stats.json")
    if not path.exists():
        return {}
    mtime = path.stat().st_mtime
    if _cache.get("mtime") != mtime:
        _cache["mtime"] = mtime
        _cache["durations"] = json.loads(path.read_text()).get("duration_by_test", {})
    return _cache["durations"]


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    durations = _durations()
    items.sort(key=lambda item: durations.get(item.nodeid, 0.0))
'''


@dataclass
class Mutant:
    """One mutant: mutmut's name, its verdict and where it is in the original source."""

    name: str
    status: str
    file: str
    line: int | None = None
    mutation: str = ""
    reason: str = ""  # why it is equivalent (EQUIVALENT only)


@dataclass
class PackageResult:
    """The verdicts of one package's run."""

    package: str
    mutants: list[Mutant]
    wall_s: float
    sampled_from: int
    notes: list[str] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        """Mutants per column of :data:`COLUMNS`."""
        c = Counter(m.status if m.status in COLUMNS else "other" for m in self.mutants)
        return {col: c.get(col, 0) for col in COLUMNS}

    def score(self) -> float | None:
        """Killed + timeout over the checked, not equivalent mutants (%); None if none."""
        c = self.counts()
        checked = len(self.mutants) - c[NOT_CHECKED] - c[EQUIVALENT]
        return 100.0 * (c[KILLED] + c[TIMEOUT]) / checked if checked else None

    def survivors(self) -> list[Mutant]:
        """The mutants no test killed (survived), in file and line order."""
        return sorted(
            (m for m in self.mutants if m.status == SURVIVED),
            key=lambda m: (m.file, m.line or 0, m.name),
        )

    def score_interval(self) -> tuple[float, float] | None:
        """95 % Wilson interval of the score (%): a sample's score estimates the package's."""
        c = self.counts()
        checked = len(self.mutants) - c[NOT_CHECKED] - c[EQUIVALENT]
        if not checked:
            return None
        ci = binomtest(c[KILLED] + c[TIMEOUT], checked).proportion_ci(0.95, method="wilson")
        return 100.0 * ci.low, 100.0 * ci.high

    def equivalents(self) -> list[Mutant]:
        """The survivors listed as equivalent, in file and line order."""
        return sorted(
            (m for m in self.mutants if m.status == EQUIVALENT),
            key=lambda m: (m.file, m.line or 0, m.name),
        )


def load_equivalents(path: Path = EQUIVALENTS) -> dict[str, tuple[str, str]]:
    """Mutant name → (mutation, reason) from the list of equivalent mutants.

    The file maps each package to a list of ``{mutant, mutation, reason}``;
    a missing file is an empty list. Raises ConfigError (file, key, value)
    for anything else.
    """
    if not path.exists():
        return {}
    data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    if not isinstance(data, dict):
        raise ConfigError(str(path), "(top level)", type(data).__name__, "expected a mapping")
    out: dict[str, tuple[str, str]] = {}
    for package, entries in data.items():
        if package not in TESTS:
            raise ConfigError(str(path), str(package), package, f"not a package of {sorted(TESTS)}")
        if not isinstance(entries, list):
            raise ConfigError(str(path), str(package), entries, "expected a list of mutants")
        for i, entry in enumerate(entries):
            key = f"{package}[{i}]"
            if not isinstance(entry, dict) or set(entry) != {"mutant", "mutation", "reason"}:
                raise ConfigError(str(path), key, entry, "expected keys mutant, mutation, reason")
            values = [entry[k] for k in ("mutant", "mutation", "reason")]
            if not all(isinstance(v, str) and v.strip() for v in values):
                raise ConfigError(str(path), key, entry, "mutant, mutation, reason must be text")
            name, mutation, reason = (v.strip() for v in values)
            if not name.startswith(f"tablis_teleop.core.{package}."):
                raise ConfigError(str(path), f"{key}.mutant", name, f"not a mutant of {package}")
            if name in out:
                raise ConfigError(str(path), f"{key}.mutant", name, "listed twice")
            out[name] = (mutation, reason)
    return out


def mark_equivalents(
    mutants: Sequence[Mutant], equivalents: dict[str, tuple[str, str]]
) -> list[str]:
    """Survivors listed with the same mutation become EQUIVALENT; notes on stale entries."""
    notes = []
    for m in mutants:
        if m.status != SURVIVED or m.name not in equivalents:
            continue
        mutation, reason = equivalents[m.name]
        if mutation == m.mutation:
            m.status, m.reason = EQUIVALENT, reason
        else:
            short = m.name.rpartition(".")[2]
            notes.append(f"{short} is listed equivalent for '{mutation}', but is now: re-check it")
    return notes


def parse_results(text: str) -> dict[str, str]:
    """Mutant name → verdict from the lines ``    NAME: STATUS`` of ``mutmut results``."""
    out: dict[str, str] = {}
    for line in text.splitlines():
        name, sep, status = line.strip().partition(": ")
        if sep and "__mutmut_" in name:
            out[name] = status.strip()
    return out


def source_file(mutant_name: str) -> str:
    """The source file (relative to the repo) of a mutant, from its dotted module prefix."""
    module = mutant_name.rpartition(".")[0]
    path = "src/" + module.replace(".", "/")
    return path + "/__init__.py" if (REPO_ROOT / path).is_dir() else path + ".py"


def parse_diff(text: str) -> str:
    """``old → new`` from the unified diff of ``mutmut show``: its first removed and added line."""
    removed = added = ""
    for line in text.splitlines():
        if line.startswith(("---", "+++")):
            continue
        if line.startswith("-") and not removed:
            removed = line[1:].strip()
        elif line.startswith("+") and not added:
            added = line[1:].strip()
    return f"{removed} → {added}" if removed or added else ""


def mutant_lines(mutants_dir: Path, file: str) -> dict[str, int]:
    """Mutant name → line in the original file, from mutmut's ``.meta`` beside the mutated copy."""
    meta = mutants_dir / (file + ".meta")
    if not meta.exists():
        return {}
    spans = json.loads(meta.read_text()).get("source_span_by_key", {})
    return {name: int(span[0]) for name, span in spans.items() if span}


def mutant_names(mutants_dir: Path, package: str) -> list[str]:
    """Every mutant mutmut wrote for the package's files, sorted."""
    names: list[str] = []
    for meta in (mutants_dir / CORE / package).rglob("*.py.meta"):
        names += json.loads(meta.read_text()).get("exit_code_by_key", {})
    return sorted(names)


def sample(names: Sequence[str], max_mutants: int, seed: int) -> list[str]:
    """A seeded random sample of at most ``max_mutants`` names (all when 0), sorted."""
    if max_mutants <= 0 or max_mutants >= len(names):
        return list(names)
    return sorted(random.Random(seed).sample(list(names), max_mutants))


def mutmut_config(package: str) -> str:
    """``pyproject.toml`` of the work copy: mutmut's settings and the checkout's pytest markers."""
    tests = ", ".join(f'"{t}"' for t in TESTS[package])
    return f"""[tool.mutmut]
source_paths = ["src"]
only_mutate = ["{CORE}/{package}/*"]
also_copy = ["config", "interfaces", "mutation_fast_first.py"]
pytest_add_cli_args_test_selection = [{tests}]
pytest_add_cli_args = ["-p", "mutation_fast_first", "-p", "no:cacheprovider"]
# The statistics run already ran these tests on the unmutated code (mutmut stops
# when one fails): its clean rerun only has to collect them.
pytest_add_cli_args_clean_run = ["--collect-only"]

[tool.pytest.ini_options]
testpaths = ["tests"]
addopts = "--strict-markers"
markers = ["netns: root", "slow: graph", "wallclock: timing"]
"""


def prepare_work_dir(work: Path, package: str, reuse: bool = False) -> None:
    """A fresh copy of what the tests need (src, tests/unit, config, interfaces), mutmut's config.

    With ``reuse`` the sources, tests and mutants of an earlier copy are kept.
    """
    if not (reuse and (work / "mutants/mutmut-stats.json").exists()):
        if work.exists():
            shutil.rmtree(work)
        ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis")
        shutil.copytree(REPO_ROOT / "src/tablis_teleop", work / "src/tablis_teleop", ignore=ignore)
        shutil.copytree(REPO_ROOT / "tests/unit", work / "tests/unit", ignore=ignore)
        shutil.copy2(REPO_ROOT / "tests/conftest.py", work / "tests/conftest.py")
        shutil.copytree(REPO_ROOT / "config", work / "config", ignore=ignore)
        shutil.copytree(REPO_ROOT / "interfaces", work / "interfaces", ignore=ignore)
    (work / "mutation_fast_first.py").write_text(_FAST_FIRST_PLUGIN)
    (work / "pyproject.toml").write_text(mutmut_config(package))


def _mutmut() -> str:
    exe = Path(sys.executable).with_name("mutmut")
    found = str(exe) if exe.exists() else shutil.which("mutmut")
    if not found:
        raise FileNotFoundError("mutmut is not installed (bringup_scripts/requirements.txt)")
    return found


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["NO_COLOR"] = "1"
    return env


def run_mutmut(work: Path, args: Sequence[str], deadline: float, log: Path) -> bool:
    """Run ``mutmut ARGS`` in ``work`` until it ends or ``deadline`` (monotonic); False if cut.

    At the deadline mutmut gets SIGINT (it stops its workers and keeps the
    verdicts it has), then SIGKILL after 60 s.
    """
    with log.open("a") as out:
        proc = subprocess.Popen(
            [_mutmut(), *args],
            cwd=work,
            env=_env(),
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        try:
            proc.wait(timeout=max(1.0, deadline - time.monotonic()))
            return True
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            return False


def _capture(work: Path, args: Sequence[str]) -> str:
    return subprocess.run(
        [_mutmut(), *args], cwd=work, env=_env(), capture_output=True, text=True, check=False
    ).stdout


def collect(work: Path, names: Sequence[str], with_diffs: bool = True) -> list[Mutant]:
    """The verdict, line and (for survivors) mutation of each named mutant."""
    verdicts = parse_results(_capture(work, ["results", "--all", "true"]))
    lines: dict[str, int] = {}
    for file in {source_file(n) for n in names}:
        lines |= mutant_lines(work / "mutants", file)
    mutants = []
    for name in names:
        status = verdicts.get(name, NOT_CHECKED)
        mutation = ""
        if with_diffs and status == SURVIVED:
            mutation = parse_diff(_capture(work, ["show", name]))
        mutants.append(Mutant(name, status, source_file(name), lines.get(name), mutation))
    return mutants


def run_package(package: str, args: argparse.Namespace) -> PackageResult:
    """Copy, mutate and test one package (see the module docstring)."""
    jobs, max_mutants, seed, budget_s = args.jobs, args.max_mutants, args.seed, args.budget_min * 60
    t0 = time.monotonic()
    deadline = t0 + budget_s
    work = args.work_root / f"mutation-{package}"
    prepare_work_dir(work, package, args.reuse)
    log = work / "mutmut.log"
    notes: list[str] = []
    run_args = ["run", "--max-children", str(jobs)]
    if max_mutants > 0 and not mutant_names(work / "mutants", package):
        run_mutmut(work, [*run_args, _GENERATE_ONLY], deadline, log)
    all_names = mutant_names(work / "mutants", package)
    names = sample(all_names, max_mutants, seed) if max_mutants > 0 else all_names
    if max_mutants > 0 and not all_names:
        notes.append(f"mutmut wrote no mutants (see {log})")
        return PackageResult(package, [], time.monotonic() - t0, 0, notes)
    if not run_mutmut(work, [*run_args, *(names if max_mutants > 0 else [])], deadline, log):
        notes.append(f"stopped after the {budget_s / 60:.0f} min budget")
    if max_mutants <= 0:
        all_names = names = mutant_names(work / "mutants", package)
    mutants = collect(work, names)
    notes += mark_equivalents(mutants, load_equivalents())
    if all(m.status == NOT_CHECKED for m in mutants):
        notes.append(f"no mutant was checked (see {log})")
    return PackageResult(package, mutants, time.monotonic() - t0, len(all_names), notes)


def table(results: Sequence[PackageResult]) -> str:
    """The per-package score table (markdown)."""
    head = ["package", "mutants", *COLUMNS, "score %", "95 % interval", "wall min"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        c = r.counts()
        score = r.score()
        total = f"{len(r.mutants)}" + (
            f" of {r.sampled_from}" if r.sampled_from > len(r.mutants) else ""
        )
        cells = [r.package, total, *(str(c[k]) for k in COLUMNS)]
        ci = r.score_interval()
        cells += ["-" if score is None else f"{score:.1f}"]
        cells += ["-" if ci is None else f"{ci[0]:.0f}-{ci[1]:.0f}", f"{r.wall_s / 60:.1f}"]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def survivors_text(results: Sequence[PackageResult]) -> str:
    """Every surviving mutant as ``file:line  mutation  (name)``, grouped by package."""
    lines: list[str] = []
    for r in results:
        lines.append(f"{r.package}: {len(r.survivors())} surviving")
        lines += [f"  {note}" for note in r.notes]
        for m in r.survivors():
            where = f"{m.file}:{m.line}" if m.line else m.file
            lines.append(f"  {where}  {m.mutation}  ({m.name.rpartition('.')[2]})")
        if r.equivalents():
            lines.append(f"{r.package}: {len(r.equivalents())} equivalent ({EQUIVALENTS.name})")
        for m in r.equivalents():
            where = f"{m.file}:{m.line}" if m.line else m.file
            lines.append(f"  {where}  {m.mutation}  ({m.name.rpartition('.')[2]}): {m.reason}")
    return "\n".join(lines)


def write_summary(out: Path, results: Sequence[PackageResult], argv: Sequence[str]) -> None:
    """``mutation.json`` (every mutant) and ``mutation.md`` (table and survivors) in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    data = {
        "command": ["teleop", "bench", "mutation", *argv],
        "packages": [
            {
                **asdict(r),
                "counts": r.counts(),
                "score_percent": r.score(),
                "score_interval_95_percent": r.score_interval(),
            }
            for r in results
        ],
    }
    (out / "mutation.json").write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    md = f"{table(results)}\n\n```\n{survivors_text(results)}\n```\n"
    (out / "mutation.md").write_text(md)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``teleop bench mutation``."""
    ap = argparse.ArgumentParser(
        prog="teleop bench mutation",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--package", action="append", choices=sorted(TESTS), help="repeatable")
    ap.add_argument("--jobs", type=int, default=1, help="mutmut worker processes")
    ap.add_argument("--max-mutants", type=int, default=0, help="random sample per package; 0: all")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sample")
    ap.add_argument("--budget-min", type=float, default=25.0, help="wall minutes per package")
    ap.add_argument("--work-root", type=Path, default=Path("/tmp"), help="copies go here")
    ap.add_argument("--out", type=Path, help="write mutation.json and mutation.md here")
    ap.add_argument(
        "--reuse",
        action="store_true",
        help="keep an earlier copy's mutants and test statistics (not the checkout's edits since)",
    )
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    results = []
    for package in args.package or list(TESTS):
        print(f"{package}: mutating in {args.work_root / f'mutation-{package}'} ...", flush=True)
        result = run_package(package, args)
        results.append(result)
        print(table([result]).splitlines()[-1], flush=True)
    print(table(results))
    print(survivors_text(results))
    if args.out:
        write_summary(args.out, results, list(argv if argv is not None else sys.argv[1:]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
