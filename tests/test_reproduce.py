"""``learch-nav reproduce``: the quick run writes every figure, CSV and claim verdict, and the
same CSVs (seconds aside) when its units of work run in local processes or on a real Dask
LocalCluster of worker processes."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from reproduce_grades import GRADERS, regraded
from learch.repro import experiments, units
from learch.repro.settings import FIGURES, GOAL_CANDIDATES
from learch.core.scenario import load_scenario

CLAIM_KEYS = (
    "why-refinement", "refinement", "perception-only-stuck", "gateway-yield", "gateway-cut-in",
    "goal-features", "steps-similar", "turns-less", "trapped-less", "collides-less",
)


SHOWN = ("fig1_refinement_need", "fig2_policies", "fig3_error_with_loss", "fig7_feature_sets",
         "fig8_smoothness", "fig10_steps", "fig11_trap", "fig4_gateway_yield",
         "fig5_gateway_cut_in")
"""The figures RESULTS.md shows."""


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "learch", *args], capture_output=True,
                          text=True)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("reproduce") / "out"
    result = _cli("reproduce", "--quick", "--no-progress", "--out", str(out))
    return out, result


def _csv_without_seconds(path: Path) -> list[dict]:
    """The rows of a CSV without its wall-clock ``seconds`` column."""
    with open(path, newline="") as handle:
        return [{k: v for k, v in row.items() if k != "seconds"}
                for row in csv.DictReader(handle)]


def _same_csvs(serial: Path, other: Path) -> None:
    names = sorted(p.name for p in serial.glob("*.csv"))
    assert len(names) == len(FIGURES) + 1  # every figure's and test_behaviour.csv
    assert names == sorted(p.name for p in other.glob("*.csv"))
    for name in names:
        assert _csv_without_seconds(other / name) == _csv_without_seconds(serial / name), name


@pytest.mark.slow
def test_quick_run_succeeds(quick_run):
    out, result = quick_run
    assert result.returncode == 0, result.stderr[-3000:]
    assert "RESULTS.md" in result.stdout
    assert result.stdout.splitlines()[0] == ("reproducing the paper's experiments (quick sizes) "
                                             "on this process")


@pytest.mark.slow
@pytest.mark.parametrize("where, says", [
    (["--jobs", "2"], "on 2 local processes"),
    (["--cluster", "local:2"], "on a local Dask cluster of 2 worker processes"),
])
def test_local_processes_and_a_dask_cluster_give_the_serial_csvs(quick_run, tmp_path, where,
                                                                 says):
    serial, _ = quick_run
    result = _cli("reproduce", "--quick", "--no-progress", "--out", str(tmp_path), *where)
    assert result.returncode == 0, result.stderr[-3000:]
    assert says in result.stdout.splitlines()[0]
    _same_csvs(serial, tmp_path)
    # The claims' verdicts printed after the run, too.
    assert result.stdout.splitlines()[1:-1] == _cli_verdicts(serial)


def _cli_verdicts(out: Path) -> list[str]:
    """The verdict lines ``reproduce`` printed for the run in ``out`` (from RESULTS.md)."""
    verdicts = []
    for line in (out / "RESULTS.md").read_text().splitlines():
        if line.startswith("- **"):
            figure, _, rest = line[4:].partition(", `")
            key, _, rest = rest.partition("`: ")
            verdicts.append(f"{figure:>12}  {key:<22} {rest.partition('.**')[0]}")
    return verdicts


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
    assert set(SHOWN) <= set(FIGURES)
    for name in SHOWN:
        assert f"]({name}.png)" in text, f"RESULTS.md does not show {name}.png"
    lines = [line for line in text.splitlines() if line.startswith("- **")]
    for key in CLAIM_KEYS:
        matching = [line for line in lines if f"`{key}`" in line]
        assert len(matching) == 1, f"claim {key}: {len(matching)} lines"
        line = matching[0]
        assert any(f": {verdict}.**" in line for verdict in experiments.VERDICTS), line
        assert any(ch.isdigit() for ch in line.split("Here:", 1)[1]), line


def test_the_committed_verdicts_are_what_their_numbers_say():
    """Each claim of docs/results/RESULTS.md graded again from its CSV (tests/reproduce_grades.py)."""
    graded = regraded(Path(__file__).resolve().parent.parent / "docs" / "results")
    assert {key: written for key, (written, _) in graded.items()} == \
        {key: numbers for key, (_, numbers) in graded.items()}


def test_a_verdict_word_the_numbers_do_not_support_is_caught(tmp_path):
    import shutil

    results = Path(__file__).resolve().parent.parent / "docs" / "results"
    shutil.copytree(results, tmp_path / "r", ignore=shutil.ignore_patterns("*.png"))
    page = tmp_path / "r" / "RESULTS.md"
    page.write_text(page.read_text().replace("`refinement`: not reproduced.**",
                                             "`refinement`: reproduced.**"))
    assert regraded(tmp_path / "r")["refinement"] == ("reproduced", "not reproduced")
    # And numbers changed under a written verdict: Fig. 10's N=1 ends lowest of all.
    fig10 = tmp_path / "r" / "fig10_steps.csv"
    lines = fig10.read_text().splitlines()
    last_n1 = max(i for i, line in enumerate(lines) if line.startswith("N=1,"))
    cells = lines[last_n1].split(",")
    cells[4] = "0.001"  # error_without_loss
    lines[last_n1] = ",".join(cells)
    fig10.write_text("\n".join(lines) + "\n")
    assert regraded(tmp_path / "r")["steps-similar"] == ("reproduced", "not reproduced")


@pytest.mark.slow
def test_the_quick_run_s_verdicts_are_what_their_numbers_say(quick_run):
    out, _ = quick_run
    graded = regraded(out)
    assert set(graded) == set(CLAIM_KEYS) == set(GRADERS)
    assert {key: written for key, (written, _) in graded.items()} == \
        {key: numbers for key, (_, numbers) in graded.items()}


@pytest.mark.slow
def test_results_page_records_the_versions_it_ran_with(quick_run):
    from importlib import metadata

    out, _ = quick_run
    lines = [line for line in (out / "RESULTS.md").read_text().splitlines()
             if line.startswith("Versions: ")]
    assert len(lines) == 1
    for name in ("numpy", "scikit-learn", "learch-nav"):
        assert f"{name} {metadata.version(name)}" in lines[0]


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


@pytest.mark.parametrize("where, message", [
    (["--jobs", "0"], "--jobs: must be at least 1, got 0"),
    (["--cluster", "local:0"], "--cluster: expected local:K with K a number of workers >= 1"),
])
def test_bad_jobs_or_cluster_is_a_one_line_error(tmp_path, where, message):
    result = _cli("reproduce", "--quick", "--out", str(tmp_path / "out"), *where)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and message in result.stderr
    assert not (tmp_path / "out").exists()


def test_jobs_and_cluster_together_is_a_usage_error(tmp_path):
    result = _cli("reproduce", "--quick", "--out", str(tmp_path), "--jobs", "2",
                  "--cluster", "local:2")
    assert result.returncode == 2
    assert "not allowed with argument" in result.stderr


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


# --------------------------------------------------------------------------------------------
# The units of work: plain data in, plain data out


def _is_plain(value) -> bool:
    """Dicts with string keys, lists, strings, numbers, booleans and None only."""
    if isinstance(value, dict):
        return all(isinstance(k, str) and _is_plain(v) for k, v in value.items())
    if isinstance(value, list):
        return all(_is_plain(v) for v in value)
    return value is None or isinstance(value, (str, int, float, bool))


@pytest.mark.parametrize("sizes", [experiments.QUICK, experiments.FULL])
def test_a_run_is_named_by_plain_data(sizes):
    job = units.job_data(sizes)
    assert json.loads(json.dumps(job)) == job and _is_plain(job)
    assert units.sizes_of(json.loads(json.dumps(job))) == sizes
    for chosen in GOAL_CANDIDATES:
        keys = units.first_keys(sizes) + units.second_keys(sizes, chosen)
        assert len(set(keys)) == len(keys)
        for key in keys:
            assert isinstance(key, tuple) and key[0] in units.UNITS
            assert all(isinstance(part, (str, int, float)) for part in key)
            assert units.unit_label(key)
        assert {("learch", chosen, n) for n in sizes.steps} <= set(keys)


def test_the_second_group_waits_for_both_selection_units():
    sizes = experiments.QUICK
    first = {("selection", GOAL_CANDIDATES[0]): {}}
    assert units.next_keys(sizes, ("fig1",), {}) == []
    assert units.next_keys(sizes, ("selection", GOAL_CANDIDATES[0]), first) == []
    row = {"waypoints_reached": 3, "successes": 1, "training_error": 0.2}
    results = {("selection", f): row | {"feature_set": f, "waypoints_reached": 3 + i}
               for i, f in enumerate(GOAL_CANDIDATES)}
    added = units.next_keys(sizes, ("selection", GOAL_CANDIDATES[0]), results)
    best = GOAL_CANDIDATES[-1]
    assert added == units.second_keys(sizes, best)
    assert added[0] == ("learch", best, max(sizes.steps))  # the longest unit first


@pytest.mark.parametrize("key", [("gateway", 4), ("setting", 0.15, 3), ("fig2-demonstrator",)])
def test_a_unit_is_a_plain_function_of_its_arguments(key):
    job = units.job_data(experiments.QUICK)
    first = units.run_unit(job, key)
    assert _is_plain(first)
    again = units.run_unit(json.loads(json.dumps(job)), tuple(json.loads(json.dumps(key))))
    assert _without_seconds(again) == _without_seconds(first)


def _without_seconds(value):
    """``value`` without the wall-clock ``seconds`` of training histories."""
    if isinstance(value, dict):
        return {k: _without_seconds(v) for k, v in value.items() if k != "seconds"}
    if isinstance(value, list):
        return [_without_seconds(v) for v in value]
    return value


def test_a_gateway_record_replays_the_unit_s_commands():
    from learch.repro.gateways import gateway_record, gateway_run

    run = gateway_run(experiments.QUICK, 5)
    record = gateway_record(run)
    assert record.scenario.name == "gateway-cut-in" and record.start == tuple(run["start"])
    assert [w.last_command for w in record.worlds[1:]] == run["commands"]
    assert record.success == record.worlds[-1].done
    assert record.worlds[0].robot == record.start


def test_a_worker_refuses_other_data_formats():
    job = units.job_data(experiments.QUICK) | {"format": 0}
    with pytest.raises(ValueError, match="install the same learch-nav on every worker"):
        units.run_unit(job, ("fig2-demonstrator",))


def test_quick_sizes_are_smaller_than_full():
    quick, full = experiments.QUICK, experiments.FULL
    assert set(quick.steps) == {1, 5} and set(full.steps) == {1, 2, 3, 4, 5}
    assert quick.complex_iter < full.complex_iter and quick.simple_iter < full.simple_iter
