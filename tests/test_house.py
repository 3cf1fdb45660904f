"""Rules of the house that ruff does not check: function length, and a repository that refers to
nothing outside itself."""

from __future__ import annotations

import ast
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: the longest function in skillsim/, lines from its signature to its end, docstring included
MAX_FUNCTION_LINES = 60


def _functions(path: Path):
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            yield node.name, node.lineno, node.end_lineno - node.lineno + 1


def test_no_function_in_the_package_is_over_60_lines():
    long = [
        f"{path.relative_to(ROOT)}:{line} {name} ({length} lines)"
        for path in sorted((ROOT / "skillsim").rglob("*.py"))
        for name, line, length in _functions(path)
        if length > MAX_FUNCTION_LINES
    ]
    assert not long, "split along its steps: " + "; ".join(long)


def test_the_length_check_sees_a_long_function(tmp_path):
    body = "\n".join(f"    x{k} = {k}" for k in range(MAX_FUNCTION_LINES))
    path = tmp_path / "long.py"
    path.write_text(f"def long():\n{body}\n")
    assert list(_functions(path)) == [("long", 1, MAX_FUNCTION_LINES + 1)]


def _tracked_text_files() -> list[Path]:
    try:
        listed = subprocess.run(
            ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    suffixes = {".py", ".md", ".toml", ".txt", ".yml", ".yaml", ".cfg", ""}
    return [ROOT / name for name in listed if Path(name).suffix in suffixes]


def test_nothing_in_the_repository_refers_to_files_outside_it():
    # the development notes' names, spelt in parts so that this file does not name them
    outside = (
        "../" + "shared",
        "design" + ".md",
        "learning-v2" + ".md",
        "learning-and-hand" + ".md",
    )
    found = [
        f"{path.relative_to(ROOT)}: {word}"
        for path in _tracked_text_files()
        if path.is_file()
        for word in outside
        if word in path.read_text(errors="replace")
    ]
    assert not found, "; ".join(found)
