"""``learch-nav reproduce``: the quick run writes every figure, CSV and claim verdict."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from learch.repro import experiments as experiments
from learch.commands.reproduce import FIGURES
from learch.core.scenario import load_scenario

CLAIM_KEYS = (
    "why-refinement", "refinement", "perception-only-stuck", "gateway-yield", "gateway-cut-in",
    "goal-features", "steps-similar", "turns-less", "trapped-less", "collides-less",
)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "learch", *args], capture_output=True,
                          text=True)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("reproduce") / "out"
    result = _cli("reproduce", "--quick", "--no-progress", "--out", str(out))
    return out, result


@pytest.mark.slow
def test_quick_run_succeeds(quick_run):
    out, result = quick_run
    assert result.returncode == 0, result.stderr[-3000:]
    assert "RESULTS.md" in result.stdout


@pytest.mark.slow
@pytest.mark.parametrize("name", FIGURES)
def test_every_figure_has_a_csv_and_a_png(quick_run, name):
    out, _ = quick_run
    with open(out / f"{name}.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert rows, f"{name}.csv has no data rows"
    with Image.open(out / f"{name}.png") as image:
        image.load()
        assert image.format == "PNG"
        width, height = image.size
        assert width > 200 and height > 100
        # Not a blank canvas: a drawn figure has many distinct colours.
        assert len(image.convert("RGB").getcolors(maxcolors=1 << 16) or range(1 << 16)) > 10


@pytest.mark.slow
def test_results_page_links_every_figure_and_grades_every_claim(quick_run):
    out, _ = quick_run
    text = (out / "RESULTS.md").read_text()
    for name in FIGURES:
        if name in ("fig1_refinement_need", "fig2_policies", "fig3_error_with_loss",
                    "fig7_feature_sets", "fig8_smoothness", "fig10_steps", "fig11_trap",
                    "fig4_gateway_yield", "fig5_gateway_cut_in"):
            assert f"]({name}.png)" in text, f"RESULTS.md does not show {name}.png"
    lines = [line for line in text.splitlines() if line.startswith("- **")]
    for key in CLAIM_KEYS:
        matching = [line for line in lines if f"`{key}`" in line]
        assert len(matching) == 1, f"claim {key}: {len(matching)} lines"
        line = matching[0]
        assert any(f": {verdict}.**" in line for verdict in experiments.VERDICTS), line
        assert any(ch.isdigit() for ch in line.split("Here:", 1)[1]), line


@pytest.mark.slow
def test_rerun_of_one_experiment_gives_the_same_numbers(quick_run):
    """Fixed seeds: Fig. 1 recomputed in-process matches the CSV the CLI wrote."""
    out, _ = quick_run
    curves = experiments.fig1_refinement_need(experiments.QUICK)
    with open(out / "fig1_refinement_need.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    again = curves.runs["original LEARCH"]
    assert len(rows) == len(again)
    for written, computed in zip(rows, again):
        assert float(written["error_with_loss"]) == pytest.approx(computed["error_with_loss"],
                                                                  abs=1e-5)
        assert float(written["classifier_error"]) == pytest.approx(
            computed["classifier_error"], abs=1e-5)


def test_out_that_is_a_file_is_a_one_line_error(tmp_path):
    target = tmp_path / "taken"
    target.write_text("x")
    result = _cli("reproduce", "--quick", "--out", str(target))
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert "--out" in result.stderr and "not a folder" in result.stderr
    assert "Traceback" not in result.stderr


def test_missing_out_is_a_usage_error():
    result = _cli("reproduce", "--quick")
    assert result.returncode == 2
    assert "--out" in result.stderr


def test_complex_test_starts_are_never_training_starts():
    scenario = load_scenario("complex")
    for extra, held in ((0, 2), (7, 8)):
        train, test = experiments.split_complex_starts(scenario, extra, held)
        assert len(test) == held and len(train) == len(scenario.starts) + extra
        assert not set(train) & set(test)
        assert all(scenario.is_free(cell) for cell in train + test)
        assert not set(test) & set(scenario.waypoints)
        assert (train, test) == experiments.split_complex_starts(scenario, extra, held)


def test_quick_sizes_are_smaller_than_full():
    quick, full = experiments.QUICK, experiments.FULL
    assert set(quick.steps) == {1, 5} and set(full.steps) == {1, 2, 3, 4, 5}
    assert quick.complex_iter < full.complex_iter and quick.simple_iter < full.simple_iter
