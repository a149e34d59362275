"""The app's own import order (docs/architecture.md, ``app/``), checked by the import-linter
contracts ``app-episodes`` and ``app-below-the-page`` of pyproject.toml: the episodes never
import the page, its tabs or its words (:mod:`learch_app.text`), and nothing below the page
imports viser or the page. Each contract is shown able to break: a forbidden import added to
a copy of the packages breaks it. Every module of the app is either below the page (in the
contract) or part of the page, so a new module has to be placed.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from test_layers import CONTRACTS, ROOT, _append, _copy, _lint

APP_CONTRACTS = ("app-episodes", "app-below-the-page")
PAGE = {"learch_app", "learch_app.gui", "learch_app.scene", "learch_app.server",
        "learch_app.screenshots", "learch_app.viser_shims", "learch_app.tabs"}
"""The page: the modules that may import viser (``learch_app`` is the package's own face)."""


def _lint_app(where: Path):
    return _lint(where, *(arg for c in APP_CONTRACTS for arg in ("--contract", c)))


def _contract(contract_id: str) -> dict:
    return next(c for c in CONTRACTS.values() if c.get("id") == contract_id)


def test_the_app_contracts_are_these_two():
    """Each ``app-`` contract has its mutation tests below."""
    assert sorted(c["id"] for c in CONTRACTS.values()
                  if c.get("id", "").startswith("app-")) == sorted(APP_CONTRACTS)


def test_the_app_contracts_are_kept():
    result = _lint_app(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"{len(APP_CONTRACTS)} kept, 0 broken" in result.stdout


def test_every_app_module_is_placed():
    below = set(_contract("app-below-the-page")["source_modules"])
    modules = set()
    for path in (ROOT / "app").rglob("*.py"):
        parts = ("learch_app", *path.relative_to(ROOT / "app").with_suffix("").parts)
        parts = parts[:-1] if parts[-1] == "__init__" else parts
        modules.add(".".join(parts[:2]))  # a package (episodes, tabs) is placed whole
    assert modules - below - PAGE == set(), "place these modules in pyproject.toml's contract"
    assert not below & PAGE


@pytest.mark.parametrize("line", ["from learch_app import text  # noqa",
                                  "from learch_app.tabs import base  # noqa",
                                  "import learch_app.gui  # noqa",
                                  "from learch_app.scene import WorldScene  # noqa"])
def test_an_episode_importing_the_page_or_its_words_breaks_the_contract(tmp_path, line):
    where = _copy(tmp_path)
    _append(where / "learch_app" / "episodes" / "common.py", line)
    result = _lint_app(where)
    assert result.returncode != 0
    assert f"{_contract('app-episodes')['name']} BROKEN" in result.stdout


@pytest.mark.parametrize(("module", "line"), [("store.py", "import viser  # noqa"),
                                              ("session.py", "import viser.uplot  # noqa"),
                                              ("trainer.py", "from learch_app import gui  # noqa")])
def test_viser_or_the_page_below_the_page_breaks_the_contract(tmp_path, module, line):
    where = _copy(tmp_path)
    _append(where / "learch_app" / module, line)
    result = _lint_app(where)
    assert result.returncode != 0
    assert f"{_contract('app-below-the-page')['name']} BROKEN" in result.stdout
