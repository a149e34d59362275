"""The README's speed tables come from one bench run (benchmarks/readme_tables.py): every figure
and verdict of the tables is the run's own, so a changed figure changes the table."""
import copy
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "bench"
spec = importlib.util.spec_from_file_location("readme_tables", ROOT / "benchmarks" / "readme_tables.py")
readme_tables = importlib.util.module_from_spec(spec)
spec.loader.exec_module(readme_tables)


@pytest.fixture(scope="module")
def run():
    return (json.loads((DATA / "bench-2026-12-24.json").read_text()),
            json.loads((DATA / "scale-2026-12-24.json").read_text()))


def _row(text: str, start: str) -> list[str]:
    (line,) = [line for line in text.splitlines() if line.startswith(start)]
    return [cell.strip() for cell in line.strip("|").split("|")]


def test_every_target_of_the_run_is_a_row_with_its_figure_and_verdict(run):
    result, scale = run
    text = readme_tables.tables(result, scale, "24 December 2026")
    targets = result["targets"] + result["train_large"]["targets"] + result["teach"]["targets"] \
        + result["gym"]["targets"]
    for target in targets:
        cells = _row(text, f"| {target['what']} |")
        assert cells[2] == readme_tables._number(target["measured"])
        assert ("missed" in cells[4]) == (target["met"] is False)
    assert sum("(`--scale`)" in line for line in text.splitlines()) == len(scale["targets"])


def test_a_changed_figure_changes_the_table(run):
    result, scale = run
    slower = copy.deepcopy(result)
    slower["act_ms"]["fast"]["5"] = 123.456
    slower["act_speedup"]["5"] = 7.0
    text = readme_tables.tables(slower, None, "x")
    assert _row(text, "| 5 |")[1:] == ["123.46", f"{result['act_ms']['exhaustive']['5']:.1f}", "7x"]
    assert "load average 24.6" in text and "`learch-nav bench` 839 s" in text


def test_a_missing_file_is_one_line_naming_it(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        readme_tables.main([str(tmp_path / "gone.json"), "--date", "x"])
    assert stop.value.code == 2
    assert capsys.readouterr().err == f"readme_tables: {tmp_path / 'gone.json'}: no such file\n"
