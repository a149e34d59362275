"""Model files (docs/design.md §3): JSON round trip bit for bit, one-line errors for bad files."""

from __future__ import annotations

import json
import re
import math

import numpy as np
import pytest

from learch.expert.demonstrator import Demonstrator
from learch.core.errors import UserError
from learch.learn.learner import Learch
from learch.learn.model_file import FORMAT, VERSION, ModelError
from learch.core.scenario import load_scenario
from learch.learn.search import fast_search


@pytest.fixture(scope="module")
def trained():
    scenario = load_scenario("complex")
    demos = [Demonstrator().demonstrate(scenario, seed=seed) for seed in range(2)]
    model = Learch(n_steps=3, feature_set="window+control+goal", n_iter=4, step_size=0.7,
                   step_schedule="sqrt", random_state=3).fit(demos)
    return model, demos


@pytest.fixture
def saved(trained, tmp_path):
    model, _ = trained
    return model.save(tmp_path / "model.json")


def test_round_trip_acts_exactly_as_the_saved_model(trained, saved):
    model, demos = trained
    loaded = Learch.load(saved)
    assert loaded.get_params() == model.get_params()
    assert loaded.feature_set_ == model.feature_set_ and loaded.n_steps == 3
    assert loaded.rounds_ == model.rounds_
    for world in demos[1].worlds()[::7]:
        assert loaded.plan(world) == model.plan(world)
        assert loaded.act(world) == model.act(world)
        a = fast_search(world, model.model_, model._featurizer(world.scenario))
        b = fast_search(world, loaded.model_, loaded._featurizer(world.scenario))
        assert np.array_equal(a.log_costs, b.log_costs)
    for mine, theirs in zip(model.history_, loaded.history_):
        assert {k: v for k, v in mine.to_dict().items() if k not in ("seconds", "classifier_error")} == \
            {k: v for k, v in theirs.to_dict().items() if k not in ("seconds", "classifier_error")}
        assert mine.classifier_error == theirs.classifier_error or (
            math.isnan(mine.classifier_error) and math.isnan(theirs.classifier_error))
        assert math.isnan(theirs.seconds)
    assert loaded.save(saved.with_name("again.json")).read_bytes() == saved.read_bytes()


def test_the_file_is_plain_json_with_format_and_version(saved):
    doc = json.loads(saved.read_text())
    assert doc["format"] == FORMAT and doc["version"] == VERSION
    assert doc["n_steps"] == 3 and doc["feature_set"] == "window+control+goal"
    assert doc["loss"] == "manhattan"
    assert set(doc["rounds"][0]) == {"eta", "feature", "threshold", "left", "right", "weight"}
    assert [p.name for p in saved.parent.iterdir()] == ["model.json"]  # no temporary left behind


def test_a_loaded_model_can_continue_training(trained, saved):
    model, demos = trained
    loaded = Learch.load(saved)
    loaded.partial_fit(demos[:1], n_iter=1)
    assert len(loaded.history_) == len(model.history_) + 1
    assert loaded.rounds_[:len(model.rounds_)] == model.rounds_


def test_saving_an_unfitted_model_is_refused(tmp_path):
    with pytest.raises(ModelError, match="unfitted"):
        Learch().save(tmp_path / "m.json")


def edit(saved, change):
    doc = json.loads(saved.read_text())
    change(doc)
    saved.write_text(json.dumps(doc))
    return saved


@pytest.mark.parametrize("damage, message", [
    (lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]), r"corrupt or truncated model file"),
    (lambda p: p.write_bytes(b"\x00\xff\xfe garbage"), r"not a learch-nav model file \(not UTF-8"),
    (lambda p: p.write_text("[1, 2, 3]"), r"format: not a learch-nav model file"),
    (lambda p: p.write_text('{"format": "learch-nav/behaviour-cloning", "version": 1}'),
     r"format: .*found 'learch-nav/behaviour-cloning'"),
    (lambda p: edit(p, lambda d: d.update(version=99)), r"version: unsupported model version 99"),
    (lambda p: edit(p, lambda d: d.update(version=1)), r"version: model version 1 predates .* retrain it"),
    (lambda p: edit(p, lambda d: d.pop("rounds")), r"rounds: missing"),
    (lambda p: edit(p, lambda d: d["rounds"][0].pop("threshold")), r"rounds\[0\]\.threshold: missing"),
    (lambda p: edit(p, lambda d: d["rounds"][1]["weight"].pop()), r"rounds\[1\]\.weight: expected \d+ numbers"),
    (lambda p: edit(p, lambda d: d["rounds"][0]["feature"].__setitem__(0, 10 ** 6)),
     r"rounds\[0\]\.feature\[0\]: index 1000000 out of range"),
    (lambda p: edit(p, lambda d: d["rounds"][0]["left"].__setitem__(0, 0.5)), r"rounds\[0\]\.left\[0\]"),
    (lambda p: edit(p, lambda d: d["rounds"][0].update(eta="fast")), r"rounds\[0\]\.eta: expected a finite number"),
    (lambda p: edit(p, lambda d: d.update(feature_set="eyes")), r"feature_set: unknown feature set 'eyes'"),
    (lambda p: edit(p, lambda d: d["params"].update(colour="red")), r"params\.colour: unknown parameter"),
    (lambda p: edit(p, lambda d: d["history"][0].pop("updated")), r"history\[0\]\.updated: missing"),
    (lambda p: edit(p, lambda d: d["history"].pop()), r"history: \d+ updated iterations but \d+ rounds"),
])
def test_bad_files_raise_one_line_model_errors(saved, damage, message):
    damage(saved)
    with pytest.raises(ModelError, match=message) as caught:
        Learch.load(saved)
    text = str(caught.value)
    assert "\n" not in text and text.startswith(str(saved))
    assert isinstance(caught.value, UserError)


def test_a_missing_file_is_a_model_error(tmp_path):
    with pytest.raises(ModelError, match=r"no such model file"):
        Learch.load(tmp_path / "nothing.json")


def test_a_loaded_path_feature_model_continues_as_the_saved_one_would(tmp_path):
    """A loaded ``+turn`` model rebuilds its training set from its rounds: its per-path scores
    get every saved round too, so continuing gives the rounds the model in memory gives."""
    scenario = load_scenario("complex")
    demos = [Demonstrator(noise=0.2).demonstrate(scenario, seed=seed) for seed in range(2)]
    model = Learch(n_steps=2, feature_set="window+control+goal-geodesic+turn", n_iter=3).fit(demos)
    loaded = Learch.load(model.save(tmp_path / "turn.json"))
    model.partial_fit([], n_iter=3)
    loaded.partial_fit(demos, n_iter=3)
    assert loaded.rounds_ == model.rounds_
    assert [r.mismatches_with_loss for r in loaded.history_] == [r.mismatches_with_loss for r in model.history_]


def test_the_new_parameters_are_stored_and_a_file_without_them_takes_the_defaults(trained, saved):
    """Files written before ``cost``, ``safety`` and ``train_safety`` existed still load (same
    version): the missing parameters are ``indexed``, ``off`` and ``off``."""
    model, demos = trained
    params = json.loads(saved.read_text())["params"]
    assert (params["cost"], params["safety"], params["train_safety"]) == ("indexed", "off", "off")
    edit(saved, lambda d: [d["params"].pop(k) for k in ("cost", "safety", "train_safety")])
    loaded = Learch.load(saved)
    assert (loaded.cost, loaded.safety, loaded.train_safety) == ("indexed", "off", "off")
    assert loaded.rounds_ == model.rounds_
    world = demos[1].worlds()[3]
    assert loaded.plan(world) == model.plan(world)


def test_a_shared_shielded_model_round_trips(trained, tmp_path):
    _, demos = trained
    model = Learch(n_steps=2, n_iter=2, cost="shared", safety="off", train_safety="filter",
                   feature_set="window+control+goal-route+turn+collision").fit(demos)
    loaded = Learch.load(model.save(tmp_path / "shared.json"))
    assert loaded.get_params() == model.get_params()
    for world in demos[0].worlds()[::9]:
        assert loaded.plan(world) == model.plan(world)


@pytest.mark.parametrize("name, value, words", [
    ("safety", "sometimes", "params.safety: The 'safety' parameter of Learch must be a str among"),
    ("cost", 3, "params.cost: The 'cost' parameter"),
    ("train_safety", None, "params.train_safety: The 'train_safety' parameter"),
])
def test_a_bad_new_parameter_in_a_file_is_one_line(saved, name, value, words):
    edit(saved, lambda d: d["params"].update({name: value}))
    with pytest.raises(ModelError, match=re.escape(words)) as caught:
        Learch.load(saved)
    assert "\n" not in str(caught.value) and str(caught.value).startswith(str(saved))


@pytest.mark.parametrize("change, field", [
    (lambda d: d["params"].pop("n_steps"), "params.n_steps: missing"),
    (lambda d: d["params"].pop("n_stumps"), "params.n_stumps: missing"),
    (lambda d: d.update(n_steps=50), "n_steps: must be at most 5"),
    (lambda d: d.update(feature_set=["window"]), "feature_set: unknown feature set"),
    (lambda d: d["params"].update(search=7), "params.search"),
    (lambda d: d["params"].update(n_stumps=-3), "params.n_stumps"),
])
def test_model_files_with_missing_or_bad_parameters_are_refused(saved, change, field):
    doc = json.loads(saved.read_text())
    change(doc)
    saved.write_text(json.dumps(doc))
    with pytest.raises(ModelError, match=re.escape(field)) as caught:
        Learch.load(saved)
    assert str(caught.value).startswith(str(saved)) and "\n" not in str(caught.value)


def test_model_files_before_the_safety_parameters_load_with_their_defaults(saved):
    doc = json.loads(saved.read_text())
    for name in ("cost", "safety", "train_safety"):
        doc["params"].pop(name)
    saved.write_text(json.dumps(doc))
    model = Learch.load(saved)
    assert (model.cost, model.safety, model.train_safety) == ("indexed", "off", "off")


def test_an_oversized_model_file_is_refused_before_parsing(saved, monkeypatch):
    from learch.learn import model_file

    monkeypatch.setattr(model_file, "MAX_MODEL_BYTES", 100)
    with pytest.raises(ModelError, match="larger than|too large|bytes"):
        Learch.load(saved)
