"""The app's shape (docs/architecture.md): small files and functions, no viser
below the page, and a page that reads episodes through their frozen views only."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

APP = Path(__file__).resolve().parents[1] / "app"
FILES = sorted(APP.rglob("*.py"))
PAGE = {"gui.py", "scene.py", "server.py", "screenshots.py", "viser_shims.py"}
"""Modules that may use viser, besides the learch_app.tabs package."""


def _rel(path: Path) -> str:
    return path.relative_to(APP.parent).as_posix()


def _imports(tree: ast.Module) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("path", FILES, ids=_rel)
def test_files_and_functions_are_small(path):
    source = path.read_text(encoding="utf-8")
    assert len(source.splitlines()) <= 500, f"{_rel(path)} has over 500 lines"
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            assert length <= 80, f"{_rel(path)}:{node.lineno} {node.name} has {length} lines"


@pytest.mark.parametrize("path", [p for p in FILES if p.parent.name != "tabs"
                                  and p.name not in PAGE], ids=_rel)
def test_no_viser_below_the_page(path):
    imports = _imports(ast.parse(path.read_text(encoding="utf-8")))
    page = {"viser", "learch_app.gui", "learch_app.scene", "learch_app.server", "learch_app.screenshots"}
    assert not {name for name in imports
                if name.split(".")[0] == "viser" or name in page or name.startswith("learch_app.tabs")}


@pytest.mark.parametrize("path", [p for p in FILES if p.parent.name == "tabs"
                                  or p.name == "gui.py"], ids=_rel)
def test_the_page_takes_no_episode_lock_and_dispatches_on_no_label(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr == "_lock":
            pytest.fail(f"{_rel(path)}:{node.lineno} takes a private lock")
        # a callback finding its action by the label clicked: only a ButtonRow reads it,
        # from the values its buttons were built with
        if isinstance(node, ast.Attribute) and ast.unparse(node) == "event.target.value":
            if path.name != "base.py":
                pytest.fail(f"{_rel(path)}:{node.lineno} reads the label clicked")
        if isinstance(node, ast.Subscript) and ast.unparse(node.slice) == "event.target.value":
            if ast.unparse(node.value) != "self._values":
                pytest.fail(f"{_rel(path)}:{node.lineno} dispatches on a label")
