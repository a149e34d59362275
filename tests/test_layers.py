"""The library's layering (docs/architecture.md), checked by import-linter over the import graph.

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
    for name in ("learch", "app"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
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


@pytest.mark.parametrize("line", ["import viser  # noqa", "from app import server  # noqa"])
def test_the_library_importing_viser_or_the_app_breaks_the_contract(tmp_path, line):
    where = _copy(tmp_path)
    _append(where / "learch" / "learn" / "search.py", line)
    result = _lint(where)
    assert result.returncode != 0
    assert "never imports viser" in result.stdout and "BROKEN" in result.stdout
