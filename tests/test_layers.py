"""The library's layering (docs/architecture.md), checked by import-linter over the import graph,
and the size of its modules and functions (the tests' too).

The contracts live in pyproject.toml (``[tool.importlinter]``): the ``layers`` contract, one
``forbidden`` contract per row of the architecture's table (named after the row's folder), the
commands' ``independence`` and the library's ban on viser and the app. A test reads the table
and checks the contracts say the same, row for row; the mutation tests add to a copy of the
packages an import each contract forbids and check that the contract then breaks, so the
first test can fail.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).with_name("lint-imports")


def _config() -> dict:
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]


CONTRACTS = {contract["name"]: contract for contract in _config()["contracts"]}


def _lint(where: Path, *options: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(where), COLUMNS="1000")  # a contract per line
    return subprocess.run(
        [str(LINT), "--no-cache", "--config", str(where / "pyproject.toml"), *options],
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


def _broken(stdout: str) -> set[str]:
    """The names of the contracts import-linter reports broken."""
    return {name for name in CONTRACTS if re.search(rf"^{re.escape(name)} BROKEN", stdout, re.M)}


def test_layers_are_kept():
    result = _lint(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"{len(CONTRACTS)} kept, 0 broken" in result.stdout
    assert len(CONTRACTS) == 17 + 2  # the library's, and the app's (tests/test_app_layers.py)


# --- the table of docs/architecture.md, row for row -----------------------------------------

@dataclass(frozen=True)
class Row:
    rank: float
    module: str            # learch.core, learch.policies, ...
    folders: str           # the cell before ';': "everything below" or backticked folder names
    third_party: frozenset  # the import names after ';'


def table_rows() -> list[Row]:
    """The library's rows of the architecture's table "Folders and what each may import"."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text.split("## Folders and what each may import", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) != 4 or not cells[1].startswith("`learch/"):
            continue
        module = cells[1].strip("`").removesuffix("/").removesuffix(".py").replace("/", ".")
        folders, _, outside = cells[3].partition(";")
        outside = re.sub(r"\([^)]*\)", "", outside)
        rows.append(Row(float(cells[0]), module, re.sub(r"\([^)]*\)", "", folders),
                        frozenset(name.strip() for name in outside.split(",") if name.strip())))
    return rows


def allowed_folders(row: Row, rows: list[Row]) -> set[str]:
    if "everything below" in row.folders:
        return {other.module for other in rows if other.rank < row.rank}
    return {f"learch.{name}" for name in re.findall(r"`([a-z_]+)`", row.folders)}


def third_party_of_the_library() -> set[str]:
    """The top-level third-party packages some module of ``learch`` imports (the standard
    library and the project's own packages left out)."""
    import grimp

    graph = grimp.build_graph("learch", "learch_app", include_external_packages=True)
    imported = {name.split(".")[0] for module in graph.modules if module.startswith("learch.")
                for name in graph.find_modules_directly_imported_by(module)}
    return imported - set(sys.stdlib_module_names) - {"learch", "learch_app"}


def row_contract(module: str) -> dict:
    found = [c for name, c in CONTRACTS.items() if name.startswith(f"{module} imports only")]
    assert len(found) == 1, f"one contract named '{module} imports only ...' in pyproject.toml"
    return found[0]


def test_the_table_names_every_folder_of_the_library():
    folders = {f"learch.{p.stem if p.is_file() else p.name}" for p in (ROOT / "learch").iterdir()
               if (p.is_dir() and (p / "__init__.py").exists())
               or (p.suffix == ".py" and p.stem not in {"__init__", "__main__"})}
    assert {row.module for row in table_rows()} == folders


@pytest.mark.parametrize("row", table_rows(), ids=lambda row: row.module)
def test_each_row_of_the_table_is_one_forbidden_contract(row):
    """A row's contract forbids exactly what the row does not allow: the folders of its rank
    and below it does not name (the ``layers`` contract forbids those above), and the library's
    third-party packages it does not name; direct imports, as the table's cells are."""
    rows = table_rows()
    lower = {other.module for other in rows if other.rank <= row.rank} - {row.module}
    third_party = third_party_of_the_library()
    assert row.third_party <= third_party | {"viser"}, "a package the library does not import"
    contract = row_contract(row.module)
    assert contract["type"] == "forbidden" and contract["source_modules"] == [row.module]
    assert contract.get("allow_indirect_imports") in (True, "true", "True")
    expected = (lower - allowed_folders(row, rows)) | (third_party - row.third_party)
    assert set(contract["forbidden_modules"]) == expected


def test_no_row_that_names_its_folders_imports_the_package_face():
    """``learch/__init__.py`` imports on first use from every folder up to ``evaluation``: a
    module of a row that names its folders must not reach them through ``import learch``
    (the contracts see that import only as one of the package itself)."""
    import grimp

    graph = grimp.build_graph("learch", include_external_packages=False)
    restricted = [row.module for row in table_rows() if "everything below" not in row.folders]
    face_importers = graph.find_modules_that_directly_import("learch")
    assert sorted(m for m in face_importers if m.startswith(tuple(restricted))) == []
    assert "learch.parallel.runner" in face_importers  # the check sees such an import


def test_the_layers_contract_orders_the_rows_of_the_table():
    (layers,) = [c["layers"] for c in CONTRACTS.values() if c["type"] == "layers"]
    by_rank: dict[float, set] = {}
    for row in table_rows():
        by_rank.setdefault(row.rank, set()).add(row.module)
    assert [set(layer.replace(" ", "").split("|")) for layer in layers] == \
        [by_rank[rank] for rank in sorted(by_rank, reverse=True)]


def test_every_command_module_is_independent_of_the_others():
    (independence,) = [c for c in CONTRACTS.values() if c["type"] == "independence"]
    commands = {f"learch.commands.{p.stem}" for p in (ROOT / "learch" / "commands").glob("*.py")}
    assert set(independence["modules"]) == commands - {"learch.commands.__init__",
                                                       "learch.commands.common"}


# --- each contract able to break -------------------------------------------------------------

MUTATIONS = {
    # contract (its name's start): the file that gets the import, the import
    "learch is layered": ("core/world.py", "from learch.learn import learner"),
    "the library never imports viser": ("learn/search.py", "import viser"),
    "commands never import one another": ("commands/replay.py", "from learch.commands import eval"),
    "learch.cli imports only": ("cli.py", "import sklearn"),
    "learch.commands imports only": ("commands/show.py", "import PIL"),
    "learch.repro imports only": ("repro/units.py", "import joblib"),
    "learch.sweep imports only": ("sweep/report.py", "import matplotlib"),
    "learch.teach imports only": ("teach/help.py", "import gymnasium"),
    "learch.parallel imports only": ("parallel/runner.py", "import matplotlib"),
    "learch.policies imports only": ("policies.py", "from learch.demos import files"),
    "learch.evaluation imports only": ("evaluation/episodes.py", "import learch.learn.learner"),
    "learch.learn imports only": ("learn/features.py", "import learch.render.image"),
    "learch.expert imports only": ("expert/costs.py", "import sklearn"),
    "learch.gym imports only": ("gym/env.py", "import matplotlib"),
    "learch.demos imports only": ("demos/record.py", "import numpy"),
    "learch.render imports only": ("render/ascii.py", "import yaml"),
    "learch.core imports only": ("core/world.py", "import PIL"),
}


def _contract_named(start: str) -> str:
    (name,) = [name for name in CONTRACTS if name.startswith(start)]
    return name


def test_every_contract_has_a_mutation():
    # the app's contracts (ids app-...) have theirs in tests/test_app_layers.py
    library = [name for name, c in CONTRACTS.items() if not c.get("id", "").startswith("app-")]
    assert sorted(_contract_named(start) for start in MUTATIONS) == sorted(library)


@pytest.mark.parametrize("start", sorted(MUTATIONS))
def test_an_import_the_contract_forbids_breaks_it(tmp_path, start):
    file, line = MUTATIONS[start]
    where = _copy(tmp_path)
    _append(where / "learch" / file, f"{line}  # noqa")
    result = _lint(where)
    assert result.returncode != 0
    name = _contract_named(start)
    assert name in _broken(result.stdout), result.stdout
    importer = "learch." + file.removesuffix(".py").replace("/", ".")
    imported = line.split()[1]
    assert re.search(rf"{re.escape(importer)} -> {re.escape(imported)}", result.stdout), \
        result.stdout


def test_the_library_importing_the_app_breaks_the_contract(tmp_path):
    where = _copy(tmp_path)
    _append(where / "learch" / "learn" / "search.py", "from learch_app import server  # noqa")
    result = _lint(where)
    assert _contract_named("the library never imports viser") in _broken(result.stdout)


# --- sizes -----------------------------------------------------------------------------------

def _sizes(root: Path, folders=("learch", "app", "tests")):
    """(file, lines) and (file, function, lines) of every module of the packages and tests."""
    import ast

    for path in sorted(p for folder in folders for p in (root / folder).rglob("*.py")):
        source = path.read_text()
        yield path.relative_to(root), None, len(source.splitlines())
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield path.relative_to(root), node.name, node.end_lineno - node.lineno + 1


def test_modules_and_functions_stay_small():
    too_big = [(str(f), name, n) for f, name, n in _sizes(ROOT)
               if (name is None and n > 500) or (name is not None and n > 80)]
    assert too_big == [], "files over 500 lines or functions over 80: " + repr(too_big)


def test_the_size_check_sees_a_long_function_and_a_long_test_file(tmp_path):
    for folder in ("learch", "app", "tests"):
        (tmp_path / folder).mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(90))
    (tmp_path / "learch" / "long.py").write_text(f"def long():\n{body}\n")
    (tmp_path / "tests" / "test_long.py").write_text("x = 1\n" * 501)
    sizes = list(_sizes(tmp_path))
    assert [(name, n) for _, name, n in sizes if name] == [("long", 91)]
    assert (Path("tests/test_long.py"), None, 501) in sizes
