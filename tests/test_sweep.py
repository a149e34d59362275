"""`learch-nav sweep`: spec checks, the grid's files, and the same results.csv whether cells
run serially, in local processes (joblib) or on a real Dask LocalCluster of worker processes."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import shutil
import sys
from pathlib import Path

import pytest
import yaml

from learch.cli import main
from learch.core.scenario import bundled_dir, load_scenario
from learch.sweep import COLUMNS, METRICS, load_spec, parse_spec, run_cell
from learch.sweep.cell import demonstrations
from learch.sweep.runners import run_cells
from learch.sweep.spec import ScenarioRef, SpecError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "benchmarks" / "sweep_example.yaml"

# Tiny: 2 seeds x 2 option sets x 2 N = 8 cells on small worlds, about a second in all. The
# option sets are listed out of alphabetical order (perception only fails where the default
# set succeeds, so rows differ), and one test scenario is a file beside the spec, so its text
# travels to the workers.
TINY = {
    "train": ["smooth-turn"],
    "test": ["trap", "turn-copy.yaml"],
    "demos": 2,
    "steps": [1, 2],
    "seeds": [1, 0],
    "episodes": 3,
    "options": {"plain": {"n_iter": 3}, "window": {"n_iter": 3, "feature_set": "window"}},
}
TESTS = ("trap", "turn-copy.yaml")


def copy_scenario(folder: Path) -> Path:
    """The scenario file TINY names beside its spec."""
    return shutil.copy(bundled_dir() / "smooth-turn.yaml", folder / "turn-copy.yaml")


def write_spec(folder: Path, data: dict, name: str = "tiny.yaml") -> Path:
    copy_scenario(folder)
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run_cli(argv: list[str], capsys) -> str:
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return captured.out


def one_line_error(capsys, argv) -> str:
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 2, captured
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("learch-nav: error: ")
    assert "Traceback" not in captured.err
    return lines[0]


def read_rows(path: Path) -> list[dict]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


@pytest.fixture(scope="module")
def tiny_spec(tmp_path_factory) -> Path:
    return write_spec(tmp_path_factory.mktemp("spec"), TINY)


@pytest.fixture(scope="module")
def serial_run(tiny_spec, tmp_path_factory) -> tuple[Path, str]:
    """The tiny sweep run serially: its folder and what the command printed."""
    out = tmp_path_factory.mktemp("serial")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["sweep", str(tiny_spec), "--out", str(out)]) == 0
    return out, printed.getvalue()


@pytest.fixture(scope="module")
def serial_out(serial_run) -> Path:
    return serial_run[0]


# --------------------------------------------------------------------------------------------
# Spec checks


@pytest.mark.parametrize("change, field, words", [
    ({"colour": "red"}, "colour", "unknown key"),
    ({"demos": "four"}, "demos", "expected an integer"),
    ({"demos": 0}, "demos", "at least 1"),
    ({"train": ["no-such-world"]}, "train[0]", "unknown scenario 'no-such-world'"),
    ({"test": []}, "test", "empty list"),
    ({"steps": [1, 7]}, "steps[1]", "7 is outside 1..5"),
    ({"steps": [0]}, "steps[0]", "0 is outside 1..5"),
    ({"steps": [1, 1]}, "steps[1]", "given twice"),
    ({"seeds": []}, "seeds", "empty list"),
    ({"train": None}, "train", "got nothing"),
    ({"seeds": [0, -1]}, "seeds[1]", "at least 0"),
    ({"episodes": 1.5}, "episodes", "expected an integer"),
    ({"options": ["a", "b"]}, "options", "expected a mapping"),
    ({"options": {"fast": {"n_iters": 3}}}, "options.fast.n_iters", "unknown learner option"),
    ({"options": {"n_iters": 3}}, "options.n_iters", "unknown learner option"),
    ({"options": {"fast": {"n_steps": 3}}}, "options.fast.n_steps", "set by the spec's 'steps'"),
    ({"options": {"a": {"random_state": 3}}}, "options.a.random_state", "'seeds'"),
    ({"options": {"fast": {"n_iter": -1}}}, "options.fast.n_iter", "n_iter must be an int in the range [0, inf)"),
    ({"options": {"f": {"feature_set": "colour"}}}, "options.f.feature_set", "feature_set must be"),
    ({"options": {"f": {"refine": "sometimes"}}}, "options.f.refine", "refine must be a str among"),
    ({"options": {"a": {}, "f": 3}}, "options.f", "expected a mapping of learner options"),
    ({"expert": {"style": "wild"}}, "expert.style", "unknown style 'wild'"),
    ({"expert": {"noise": 2}}, "expert.noise", "[0, 1]"),
    ({"expert": {"mood": "calm"}}, "expert.mood", "unknown key"),
])
def test_a_bad_spec_is_one_line_naming_the_file_and_the_key(tmp_path, capsys, change, field,
                                                             words):
    spec = write_spec(tmp_path, {**TINY, **change}, name="bad.yaml")
    line = one_line_error(capsys, ["sweep", str(spec), "--out", str(tmp_path / "out")])
    assert f"bad.yaml: {field}: " in line
    assert words in line
    assert not (tmp_path / "out").exists()


def test_a_missing_key_and_a_spec_that_is_no_mapping_are_named(tmp_path):
    data = {k: v for k, v in TINY.items() if k != "steps"}
    with pytest.raises(SpecError, match=r"^s\.yaml: steps: missing key$"):
        parse_spec(data, source="s.yaml", base=tmp_path)
    with pytest.raises(SpecError, match=r"^s\.yaml: expected a mapping"):
        parse_spec(["train"], source="s.yaml")


def test_a_broken_scenario_file_is_named_with_the_spec_key(tmp_path):
    copy_scenario(tmp_path)
    (tmp_path / "broken.yaml").write_text("name: broken\nmap: 3\n")
    with pytest.raises(SpecError, match=r"^s\.yaml: test\[1\]: .*broken\.yaml: [a-z]+: "):
        parse_spec({**TINY, "test": ["complex", "broken.yaml"]}, source="s.yaml", base=tmp_path)


def test_bad_yaml_and_a_missing_file_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("train: [complex\n")
    assert "bad.yaml: not valid YAML at line" in one_line_error(
        capsys, ["sweep", str(bad), "--out", str(tmp_path / "o")])
    assert "nothing.yaml: no such spec file" in one_line_error(
        capsys, ["sweep", str(tmp_path / "nothing.yaml"), "--out", str(tmp_path / "o")])


def test_bad_jobs_cluster_and_out_are_one_line(tiny_spec, tmp_path, capsys):
    base = ["sweep", str(tiny_spec), "--out"]
    assert "--jobs: must be at least 1" in one_line_error(capsys, base + [str(tmp_path), "--jobs", "0"])
    assert "--cluster: expected local:K" in one_line_error(
        capsys, base + [str(tmp_path), "--cluster", "local:0"])
    afile = tmp_path / "file"
    afile.write_text("x")
    assert "--out: exists and is not a folder" in one_line_error(capsys, base + [str(afile)])


def test_the_spec_reads_defaults_and_sorts_seeds_and_steps(tmp_path):
    spec = parse_spec({"train": "complex", "test": "trap", "demos": 1, "steps": [5, 1]},
                      source="s.yaml", base=tmp_path)
    assert spec.steps == (1, 5) and spec.seeds == (0,) and spec.episodes is None
    assert spec.options == {"default": {}}
    assert (spec.expert_style, spec.expert_noise) == ("smooth", 0.0)
    copy_scenario(tmp_path)
    flat = parse_spec({**TINY, "options": {"n_iter": 3}}, source="s.yaml", base=tmp_path)
    assert flat.options == {"default": {"n_iter": 3}}


def test_the_example_spec_is_the_issue_grid():
    spec = load_spec(EXAMPLE)
    assert [r.label for r in spec.train] == ["complex"]
    assert [r.label for r in spec.test] == ["complex-heldout-agents", "complex-heldout-waypoints"]
    assert (spec.demos, spec.steps, spec.seeds, spec.episodes) == (4, (1, 5), (0, 1), 3)
    assert len(spec.cells()) == 4


# --------------------------------------------------------------------------------------------
# What workers get


def test_workers_get_plain_data_only(tiny_spec):
    spec = load_spec(tiny_spec)
    data = spec.to_data()
    assert json.loads(json.dumps(data)) == data  # dicts, lists, strings and numbers only
    by_label = {ref["label"]: ref for ref in data["test"]}
    assert by_label["trap"]["bundled"] == "trap" and by_label["trap"]["text"] is None
    copy = by_label["turn-copy.yaml"]
    assert copy["bundled"] is None and copy["text"].startswith("name: smooth-turn")
    assert all(isinstance(v, (int, str)) for cell in spec.cells() for v in cell)


def test_a_worker_refuses_a_bundled_scenario_that_differs():
    real = load_scenario("trap")
    ref = ScenarioRef(label="trap", bundled="trap", text=None, source=real.source,
                      content_hash="0" * 64)
    with pytest.raises(Exception, match="differs from the one the sweep was started with"):
        ref.load()


def test_a_worker_refuses_other_library_versions(tiny_spec):
    job = load_spec(tiny_spec).to_data()
    job["environment"]["numpy"] = "0.0"
    with pytest.raises(Exception, match=r"this worker runs numpy .* \(the sweep's: 0\.0\): "
                                        "install the same versions"):
        run_cell(job, (0, "plain", 1))


def test_demonstrations_cycle_the_starts_from_the_seed(tiny_spec):
    job = load_spec(tiny_spec).to_data()
    starts = load_scenario("smooth-turn").starts
    for seed in (0, 1, 4):
        demos = demonstrations(job, seed)
        assert [d.start for d in demos] == [tuple(starts[(seed + i) % len(starts)])
                                            for i in range(TINY["demos"])]


def test_a_cell_is_a_function_of_its_arguments(tiny_spec):
    job = load_spec(tiny_spec).to_data()
    first = run_cell(job, (0, "plain", 1))
    again = run_cell(json.loads(json.dumps(job)), [0, "plain", 1])
    assert first == again
    assert [row["test"] for row in first] == list(TESTS)


def test_without_dask_the_cluster_error_says_how_to_install(tiny_spec, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    spec = load_spec(tiny_spec)
    with pytest.raises(Exception, match=r"pip install 'learch-nav\[cluster\]'") as caught:
        run_cells(spec.to_data(), spec.cells(), cluster="local:1", progress=False)
    assert "\n" not in str(caught.value)


# --------------------------------------------------------------------------------------------
# The files


def test_results_csv_has_the_columns_and_the_canonical_row_order(serial_out):
    text = (serial_out / "results.csv").read_text()
    assert text.splitlines()[0] == ",".join(COLUMNS)
    assert COLUMNS == ("seed", "options", "N", "test", "episodes", "success_rate", "collisions",
                       "avoidable_collisions", "stuck_rate", "direction_changes", "ticks")
    rows = read_rows(serial_out / "results.csv")
    keys = [(r["seed"], r["options"], r["N"], r["test"]) for r in rows]
    expected = [(str(seed), option, str(n), test) for seed in (0, 1)
                for option in ("plain", "window") for n in (1, 2) for test in TESTS]
    assert keys == expected
    for row in rows:
        assert row["episodes"] == "3"
        assert 0.0 <= float(row["success_rate"]) <= 1.0
        assert 1 <= float(row["ticks"]) <= 40


def test_summary_md_holds_the_mean_and_range_over_seeds(serial_out):
    rows = read_rows(serial_out / "results.csv")
    summary = (serial_out / "summary.md").read_text()
    assert summary.startswith("# Sweep tiny.yaml\n")
    assert "- train: smooth-turn (2 demonstrations each by the smooth expert)" in summary
    assert "- test: trap, turn-copy.yaml (3 episodes each)" in summary
    assert "- N: 1, 2; seeds: 0, 1" in summary
    assert "`plain`: `n_iter=3`; `window`: `n_iter=3`, `feature_set=window`" in summary
    table = [line for line in summary.splitlines() if line.startswith("| ")]
    assert table[0] == "| options | N | test | " + " | ".join(METRICS) + " |"
    body = table[2:]
    assert len(body) == 2 * 2 * 2  # options x N x test scenarios
    assert [line.split(" | ")[:3] for line in body[:3]] == [
        ["| plain", "1", "trap"], ["| plain", "1", "turn-copy.yaml"], ["| plain", "2", "trap"]]
    for line in body:
        option, n, test = (part.strip() for part in line.strip("| ").split(" | ")[:3])
        group = [r for r in rows if (r["options"], r["N"], r["test"]) == (option, n, test)]
        assert len(group) == 2
        for metric, entry in zip(METRICS, line.strip("| ").split(" | ")[3:]):
            values = [float(r[metric]) for r in group]
            mean = math.fsum(values) / 2
            assert entry == f"{mean:.2f} [{min(values):.2f}, {max(values):.2f}]"


def test_the_command_says_what_it_runs_and_writes(serial_run):
    out, printed = serial_run
    assert printed.splitlines()[0] == ("8 cells (2 seeds x 2 option sets x 2 N), 2 test "
                                       "scenarios each, on this process")
    assert f"wrote {out / 'results.csv'}" in printed
    assert f"wrote {out / 'summary.md'}" in printed
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "summary.md"]


# --------------------------------------------------------------------------------------------
# Same files whatever runs the cells


@pytest.mark.slow
def test_local_processes_give_the_serial_files(serial_out, tiny_spec, tmp_path, capsys):
    run_cli(["sweep", str(tiny_spec), "--out", str(tmp_path), "--jobs", "2"], capsys)
    assert (tmp_path / "results.csv").read_bytes() == (serial_out / "results.csv").read_bytes()
    assert (tmp_path / "summary.md").read_bytes() == (serial_out / "summary.md").read_bytes()


@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_serial_files(serial_out, tiny_spec, tmp_path, capsys):
    out = run_cli(["sweep", str(tiny_spec), "--out", str(tmp_path), "--cluster", "local:2"],
                  capsys)
    assert "on a local Dask cluster of 2 worker processes" in out
    assert (tmp_path / "results.csv").read_bytes() == (serial_out / "results.csv").read_bytes()
    assert (tmp_path / "summary.md").read_bytes() == (serial_out / "summary.md").read_bytes()
