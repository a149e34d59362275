"""`learch-nav train` and `learch-nav eval` end to end on a small folder of demonstrations."""

from __future__ import annotations

import json

import pytest

from learch.cli import main
from learch.expert.demonstrator import Demonstrator
from learch.demos.files import save_demonstration
from learch.core.scenario import load_scenario
from learch.learn.learner import Learch

SCENARIO = "smooth-turn"
RESULT_KEYS = {"model", "n_steps", "scenario", "episodes", "success_rate", "collisions",
               "avoidable_collisions", "direction_changes", "stuck_rate", "ticks"}


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demos")
    scenario = load_scenario(SCENARIO)
    expert = Demonstrator("smooth")
    for seed, start in enumerate(scenario.starts[:4]):
        save_demonstration(expert.demonstrate(scenario, start=start, seed=seed), folder)
    return folder


@pytest.fixture(scope="module")
def trained(demo_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("models")
    code = main(["train", "--demos", str(demo_dir), "--steps", "1", "2", "--n-iter", "3",
                 "--out", str(out), "--baseline", "--seed", "1"])
    assert code == 0
    return out


def one_line_error(capsys, argv) -> str:
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("learch-nav: error: ")
    assert "Traceback" not in captured.err
    return lines[0]


def test_train_writes_one_model_per_n(trained):
    assert sorted(p.name for p in trained.iterdir()) == ["baseline.json", "learch-N1.json",
                                                        "learch-N2.json"]
    for n in (1, 2):
        data = json.loads((trained / f"learch-N{n}.json").read_text())
        assert data["format"] == "learch-nav/learch-model"
        assert data["n_steps"] == data["params"]["n_steps"] == n
        # The command line's options reach the model: --n-iter 3, --seed 1, default refinement.
        assert data["params"]["n_iter"] == 3 and data["params"]["random_state"] == 1
        assert data["params"]["refine"] == "auto"
        assert [record["iteration"] for record in data["history"]] == [1, 2, 3]
        assert data["n_instances"] > 0
        assert Learch.load(trained / f"learch-N{n}.json").n_steps == n
    baseline = json.loads((trained / "baseline.json").read_text())
    assert baseline["format"] == "learch-nav/behaviour-cloning"


def test_train_prints_errors_and_paths(demo_dir, tmp_path, capsys):
    code = main(["train", "--demos", str(demo_dir), "--steps", "1", "--n-iter", "2",
                 "--out", str(tmp_path / "m"), "--refine", "never"])
    out = capsys.readouterr().out
    assert code == 0
    assert "4 demonstrations" in out
    line = next(line for line in out.splitlines() if line.startswith("N=1:"))
    for part in ("classifier error", "error with loss", "error without loss", "2 iterations"):
        assert part in line
    assert f"wrote {tmp_path / 'm' / 'learch-N1.json'}" in out


def test_train_warns_about_skipped_files(demo_dir, tmp_path, capsys):
    folder = tmp_path / "demos"
    folder.mkdir()
    for path in demo_dir.iterdir():
        (folder / path.name).write_bytes(path.read_bytes())
    (folder / "broken.yaml").write_text("commands: [up, nowhere\n")
    code = main(["train", "--demos", str(folder), "--steps", "1", "--n-iter", "1",
                 "--out", str(tmp_path / "m")])
    captured = capsys.readouterr()
    assert code == 0
    assert "warning" in captured.err and "broken.yaml" in captured.err


def test_eval_json_has_one_entry_per_model_and_scenario(trained, capsys):
    models = [str(trained / name) for name in ("learch-N1.json", "learch-N2.json", "baseline.json")]
    code = main(["eval", "--model", *models, "--policy", "demonstrator",
                 "--scenario", SCENARIO, "trap", "--episodes", "2", "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    results = json.loads(captured.out)["results"]
    assert len(results) == 4 * 2
    for entry in results:
        assert RESULT_KEYS <= set(entry)
        assert entry["episodes"] == 2
        assert 0.0 <= entry["success_rate"] <= 1.0
        assert 0.0 <= entry["avoidable_collisions"] <= entry["collisions"]
    by_model = {(e["model"], e["scenario"]): e for e in results}
    assert by_model[(models[0], SCENARIO)]["n_steps"] == 1
    assert by_model[(models[1], SCENARIO)]["n_steps"] == 2
    assert by_model[("demonstrator", SCENARIO)]["success_rate"] == 1.0
    assert by_model[("demonstrator", SCENARIO)]["n_steps"] is None
    assert by_model[("demonstrator", "trap")]["avoidable_collisions"] == 0.0


def test_eval_table_and_agreement(trained, demo_dir, capsys):
    code = main(["eval", "--model", str(trained / "learch-N1.json"), "--scenario", SCENARIO,
                 "--starts", "1,1", "0,3", "--demos", str(demo_dir)])
    out = capsys.readouterr().out
    assert code == 0
    header, row = out.strip().splitlines()
    for title in ("model", "N", "success", "collisions", "avoidable", "turns", "stuck", "ticks",
                  "agreement"):
        assert title in header.split()
    titles = header.split()
    assert titles.index("avoidable") == titles.index("collisions") + 1
    assert "learch-N1.json" in row and SCENARIO in row


def test_eval_starts_are_used(trained, capsys):
    main(["eval", "--policy", "demonstrator", "--scenario", SCENARIO, "--starts", "2,2",
          "--json"])
    (entry,) = json.loads(capsys.readouterr().out)["results"]
    assert entry["episodes"] == 1
    scenario = load_scenario(SCENARIO)
    direct = Demonstrator().demonstrate(scenario, start=(2, 2))
    assert entry["ticks"] == len(direct.commands)


def test_bad_demo_folder(tmp_path, capsys):
    line = one_line_error(capsys, ["train", "--demos", str(tmp_path / "absent"),
                                   "--out", str(tmp_path / "m")])
    assert "absent" in line
    empty = tmp_path / "empty"
    empty.mkdir()
    line = one_line_error(capsys, ["train", "--demos", str(empty), "--out", str(tmp_path / "m")])
    assert "no usable demonstration" in line
    (empty / "bad.yaml").write_text("format: learch-nav-demonstration\nversion: 2\n")
    line = one_line_error(capsys, ["train", "--demos", str(empty), "--out", str(tmp_path / "m")])
    assert "no usable demonstration" in line and "bad.yaml" in line  # one line, naming it
    (empty / "worse.yaml").write_text("[\n")
    line = one_line_error(capsys, ["train", "--demos", str(empty), "--out", str(tmp_path / "m")])
    assert "2 skipped" in line and "bad.yaml" in line


def test_bad_train_arguments(demo_dir, tmp_path, capsys):
    out = str(tmp_path / "m")
    assert "--steps" in one_line_error(
        capsys, ["train", "--demos", str(demo_dir), "--steps", "7", "--out", out])
    assert "--feature-set" in one_line_error(
        capsys, ["train", "--demos", str(demo_dir), "--feature-set", "bogus", "--out", out])
    assert "--n-iter" in one_line_error(
        capsys, ["train", "--demos", str(demo_dir), "--n-iter", "0", "--out", out])


@pytest.mark.parametrize("content", ["not json at all {", '{"format": "something"}', "[]", ""])
def test_bad_model_file(tmp_path, capsys, content):
    path = tmp_path / "model.json"
    path.write_text(content)
    line = one_line_error(capsys, ["eval", "--model", str(path), "--scenario", SCENARIO])
    assert str(path) in line


def test_missing_model_file(tmp_path, capsys):
    line = one_line_error(capsys, ["eval", "--model", str(tmp_path / "none.json"),
                                   "--scenario", SCENARIO])
    assert "no such file" in line


@pytest.mark.parametrize("name", ["learch-N1.json", "baseline.json"])
def test_model_for_other_commands(trained, capsys, name):
    # simple-static has no `down`: the control features of a smooth-turn model do not fit.
    line = one_line_error(capsys, ["eval", "--model", str(trained / name),
                                   "--scenario", "simple-static"])
    assert "simple-static" in line


def test_unknown_scenario(trained, capsys):
    line = one_line_error(capsys, ["eval", "--model", str(trained / "learch-N1.json"),
                                   "--scenario", "atlantis"])
    assert "atlantis" in line


def test_bad_eval_arguments(trained, capsys):
    model = str(trained / "learch-N1.json")
    assert "--starts" in one_line_error(
        capsys, ["eval", "--model", model, "--scenario", SCENARIO, "--starts", "a,b"])
    assert "--policy" in one_line_error(
        capsys, ["eval", "--policy", "oracle", "--scenario", SCENARIO])
    assert "--episodes" in one_line_error(
        capsys, ["eval", "--model", model, "--scenario", SCENARIO, "--episodes", "0"])
    assert "at least one" in one_line_error(capsys, ["eval", "--scenario", SCENARIO])


def test_eval_safety_shield_leaves_no_avoidable_collision_at_n1(trained, capsys):
    model = str(trained / "learch-N1.json")
    rows = {}
    for safety in ("off", "shield"):
        code = main(["eval", "--model", model, "--safety", safety, "--scenario", "complex",
                     "traps-heldout", "--json", "--max-ticks", "80"])
        captured = capsys.readouterr()
        assert code == 0, captured.err
        rows[safety] = json.loads(captured.out)["results"]
    for entry in rows["shield"]:
        assert entry["safety"] == "shield"
        # At N=1 the shield takes a collision-free command whenever one exists.
        assert entry["avoidable_collisions"] == 0.0
    assert all(entry["safety"] == "off" for entry in rows["off"])


def test_eval_adaptive_policy_row(trained, capsys):
    models = [str(trained / name) for name in ("learch-N1.json", "learch-N2.json")]
    code = main(["eval", "--model", *models, "--policy", "adaptive", "--scenario", SCENARIO,
                 "--episodes", "2", "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    results = json.loads(captured.out)["results"]
    adaptive = [e for e in results if e["model"] == "adaptive"]
    assert len(adaptive) == 1
    assert adaptive[0]["n_steps"] == "auto" and adaptive[0]["steps"] == [1, 2]
    assert adaptive[0]["episodes"] == 2
    assert (adaptive[0]["escape"], adaptive[0]["patience"]) == ("progress", 2)


def test_eval_adaptive_low_is_the_earlier_rule(trained, capsys):
    models = [str(trained / "learch-N1.json"), str(trained / "learch-N2.json")]
    code = main(["eval", "--model", *models, "--policy", "adaptive:low", "--scenario", SCENARIO,
                 "--json"])
    assert code == 0
    row = [e for e in json.loads(capsys.readouterr().out)["results"]
           if e["model"] == "adaptive:low"]
    assert len(row) == 1 and (row[0]["escape"], row[0]["patience"]) == ("low", 8)


def test_eval_adaptive_needs_two_horizons(trained, capsys):
    line = one_line_error(capsys, ["eval", "--model", str(trained / "learch-N1.json"),
                                   "--policy", "adaptive", "--scenario", SCENARIO])
    assert "--policy adaptive" in line and "at least two" in line


def test_train_on_demonstrations_with_no_instance_at_n_is_one_line(tmp_path, capsys):
    scenario = load_scenario(SCENARIO)
    demo = Demonstrator("smooth").demonstrate(scenario, seed=0)
    short = type(demo)(scenario=scenario, start=demo.start, commands=demo.commands[:2],
                       source="human", created=demo.created)
    folder = tmp_path / "short"
    save_demonstration(short, folder)
    line = one_line_error(capsys, ["train", "--demos", str(folder), "--steps", "5",
                                   "--out", str(tmp_path / "models")])
    assert "N=5: no training instances" in line and str(folder) in line


def test_a_model_that_does_not_fit_the_scenario_is_one_line_naming_file_and_field(tmp_path,
                                                                                    capsys):
    """A model of the 3-wide worlds (no ``down``) evaluated on ``complex``: the file and the
    field whose size does not fit, for LEARCH and for behaviour cloning."""
    demos, models = tmp_path / "d", tmp_path / "m"
    assert main(["demo", "--scenario", "simple-static", "--expert", "--count", "2", "--seed",
                 "1", "--out", str(demos)]) == 0
    assert main(["train", "--demos", str(demos), "--steps", "1", "--n-iter", "2", "--baseline",
                 "--out", str(models)]) == 0
    capsys.readouterr()
    for name, field in (("learch-N1.json", "step_dim"), ("baseline.json", "coef")):
        line = one_line_error(capsys, ["eval", "--model", str(models / name),
                                       "--scenario", "complex"])
        assert f"{models / name}: {field}: " in line and "does not fit" in line, line
