"""``learch-nav export`` / ``import`` without the minari extra (docs/minari.md): what the main
suite checks where minari is not installed. The datasets themselves are tests/test_minari.py,
run by scripts/test_minari.sh."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from learch.cli import main
from learch.demos.files import save_demonstration
from learch.expert.demonstrator import Demonstrator
from learch.core.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _one_line_exit_2(capsys, *argv) -> str:
    status = main(list(argv))
    out, err = capsys.readouterr()
    assert status == 2, (out, err)
    assert out == "" and err.startswith("learch-nav: error: ") and err.count("\n") == 1, err
    return err


@pytest.fixture
def demos(tmp_path) -> Path:
    save_demonstration(Demonstrator().demonstrate(load_scenario("trap"), seed=0), tmp_path / "d")
    return tmp_path / "d"


def test_without_the_extra_export_and_import_say_how_to_get_it(demos, tmp_path, capsys,
                                                               monkeypatch):
    monkeypatch.setitem(sys.modules, "minari", None)  # import minari now raises ImportError
    err = _one_line_exit_2(capsys, "export", "--demos", str(demos), "--format", "minari",
                           "--dataset-id", "learch-nav/trap/t-v0", "--out", str(tmp_path / "x"))
    assert "need the minari extra" in err and "pip install 'learch-nav[minari]'" in err
    assert not (tmp_path / "x").exists()
    err = _one_line_exit_2(capsys, "import", "--dataset", str(tmp_path / "x"),
                           "--out", str(tmp_path / "back"))
    assert "pip install 'learch-nav[minari]'" in err and not (tmp_path / "back").exists()


@pytest.mark.parametrize("dataset_id, message", [
    ("complex", "is not of the form learch-nav/<scenario>/<name>-v<version>"),
    ("learch-nav/complex/expert", "is not of the form"),
    ("other/complex/expert-v0", "is not of the form"),
    ("learch-nav/complex/ex pert-v0", "is not of the form"),
    ("learch-nav/no-such-world/expert-v0", "'no-such-world' is not a bundled scenario"),
])
def test_a_bad_dataset_id_is_one_line_before_minari_is_needed(dataset_id, message, demos,
                                                              capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "minari", None)
    err = _one_line_exit_2(capsys, "export", "--demos", str(demos), "--format", "minari",
                           "--dataset-id", dataset_id)
    assert f"--dataset-id: {dataset_id!r}" in err and message in err


def test_an_unknown_format_is_a_usage_error(demos, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["export", "--demos", str(demos), "--format", "parquet",
              "--dataset-id", "learch-nav/trap/t-v0"])
    assert exit_.value.code == 2
    assert "invalid choice: 'parquet'" in capsys.readouterr().err


def test_the_library_imports_minari_only_when_a_dataset_is_read_or_written():
    code = ("import sys, learch.gym.minari, learch.commands.export, learch.cli\n"
            "learch.cli.build_parser()\n"
            "print(sorted(m for m in ('minari', 'h5py', 'jax') if m in sys.modules))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_the_extra_is_optional_and_brings_no_jax():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert not any("minari" in dependency for dependency in project["dependencies"])
    extra = project["optional-dependencies"]["minari"]
    assert any(dependency.startswith("minari[hdf5]") for dependency in extra)
    assert not any("create" in d or "jax" in d for d in extra)
    assert (ROOT / "scripts" / "test_minari.sh").is_file()
