"""Every topic name is written once, in ``tablis_teleop/topics.py`` (issue: one cycle, one place).

This test reads the product's code (``src/``, ``sim/``) and fails on a string
literal equal to one of the names ``topics.py`` defines, anywhere but in
``topics.py``: the code imports the constant instead. Docstrings may name
topics (they are documentation); so may the tests, which check the protocol
from outside, and the graphs' YAML.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

from tablis_teleop import topics

REPO = Path(__file__).resolve().parents[2]
TOPICS_MODULE = REPO / "src" / "tablis_teleop" / "topics.py"


def _python_files() -> list[Path]:
    files = [*(REPO / "src").rglob("*.py"), *(REPO / "sim").rglob("*.py")]
    return sorted(p for p in files if p != TOPICS_MODULE)


def _names() -> dict[str, str]:
    """Each name topics.py defines -> its constant."""
    return {v: k for k, v in vars(topics).items() if k.isupper() and isinstance(v, str)}


def _docstrings(tree: ast.AST) -> set[int]:
    """The id() of each docstring constant: a module's, its classes' and functions'."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            first = node.body[0] if node.body else None
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                out.add(id(first.value))
    return out


def _topic_literals(tree: ast.AST, names: dict[str, str]) -> Iterator[tuple[int, str]]:
    """(line, name) of every string constant equal to a topic name, docstrings aside."""
    docs = _docstrings(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and node.value in names and id(node) not in docs:
            yield node.lineno, node.value


def test_the_scan_knows_every_topic_once():
    names = _names()
    assert {"/slave/sensors", "/master/state", "/operator/targets", "/clock"} <= set(names)
    constants = [k for k, v in vars(topics).items() if k.isupper() and isinstance(v, str)]
    assert len(constants) == len(names), "two constants of topics.py hold the same name"
    assert len(_python_files()) > 100


def test_topics_module_is_plain_strings():
    tree = ast.parse(TOPICS_MODULE.read_text(encoding="utf-8"))
    imports = [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]
    assert all(isinstance(n, ast.ImportFrom) and n.module == "__future__" for n in imports)


def test_no_topic_name_is_written_outside_topics_py():
    names = _names()
    found = []
    for path in _python_files():
        for line, value in _topic_literals(ast.parse(path.read_text(encoding="utf-8")), names):
            found.append(f"{path.relative_to(REPO)}:{line}: {value!r} (topics.{names[value]})")
    assert not found, "topic names outside tablis_teleop/topics.py:\n" + "\n".join(found)


def test_the_scan_fails_on_what_it_forbids():
    bad = ast.parse(
        '"""/slave/sensors"""\n'
        'SENSORS_TOPIC = "/slave/sensors"\n'
        "def f():\n"
        '    """/master/state"""\n'
        '    return rec.col("/master/state", "t_s"), t.startswith("/delay/")\n'
        'note = "/slave/sensors at 500 Hz"\n'
    )
    hits = sorted(_topic_literals(bad, _names()))
    # (docstrings and longer strings naming a topic are not hits)
    assert hits == [(2, "/slave/sensors"), (5, "/delay/"), (5, "/master/state")]
