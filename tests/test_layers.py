"""The library's layering (docs/architecture.md), checked by import-linter over the import graph,
and the size of its modules and functions.

The contracts live in pyproject.toml (``[tool.importlinter]``). The second and third tests add
a forbidden import to a copy of the packages and check that the contracts then break, so the
first test can fail.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(where: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(where))
    return subprocess.run(
        [str(LINT), "--no-cache", "--config", str(where / "pyproject.toml")],
        cwd=where, env=env, capture_output=True, text=True, timeout=120,
    )


def _copy(tmp_path: Path) -> Path:
    # app/ is the package learch_app once installed: copied under that name, the copy is the one
    # imported (PYTHONPATH comes before the installed project's finder).
    for name, package in (("learch", "learch"), ("app", "learch_app")):
        shutil.copytree(ROOT / name, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def _append(path: Path, line: str) -> None:
    path.write_text(path.read_text() + f"\n{line}\n")


def test_layers_are_kept():
    result = _lint(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 kept, 0 broken" in result.stdout


def test_a_lower_layer_importing_a_higher_one_breaks_the_contract(tmp_path):
    where = _copy(tmp_path)
    _append(where / "learch" / "core" / "world.py", "from learch.learn import learner  # noqa")
    result = _lint(where)
    assert result.returncode != 0
    assert "learch is layered" in result.stdout and "BROKEN" in result.stdout
    assert "learch.core.world -> learch.learn" in result.stdout


@pytest.mark.parametrize("line", ["import viser  # noqa", "from learch_app import server  # noqa"])
def test_the_library_importing_viser_or_the_app_breaks_the_contract(tmp_path, line):
    where = _copy(tmp_path)
    _append(where / "learch" / "learn" / "search.py", line)
    result = _lint(where)
    assert result.returncode != 0
    assert "never imports viser" in result.stdout and "BROKEN" in result.stdout


def _sizes(root: Path):
    """(file, lines) and (file, function, lines) of every module of the two packages."""
    import ast

    for path in sorted(list((root / "learch").rglob("*.py")) + list((root / "app").rglob("*.py"))):
        source = path.read_text()
        yield path.relative_to(root), None, len(source.splitlines())
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield path.relative_to(root), node.name, node.end_lineno - node.lineno + 1


def test_modules_and_functions_stay_small():
    too_big = [(str(f), name, n) for f, name, n in _sizes(ROOT)
               if (name is None and n > 500) or (name is not None and n > 80)]
    assert too_big == [], "files over 500 lines or functions over 80: " + repr(too_big)


def test_the_size_check_sees_a_long_function(tmp_path):
    (tmp_path / "learch").mkdir()
    (tmp_path / "app").mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(90))
    (tmp_path / "learch" / "long.py").write_text(f"def long():\n{body}\n")
    assert [(name, n) for _, name, n in _sizes(tmp_path) if name] == [("long", 91)]
