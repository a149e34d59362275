"""The behaviour-cloning baseline: learns a consistent demonstrator, round-trips its file."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from learch.learn.baseline import BaselineError, BehaviourCloning
from learch.demos.files import Demonstration
from learch.core.errors import UserError
from learch.evaluation.episodes import evaluate, first_command_agreement, rollout_policy
from learch.core.scenario import parse_scenario
from learch.core.world import COMMANDS, valid_commands

ROOM = """
name: room
map: |
  ........
  ........
  ........
  ........
  ........
  ........
  ........
  ........
starts: [[0, 0], [3, 0], [0, 4], [6, 1], [2, 2], [5, 0], [1, 6], [0, 2]]
waypoints: [[6, 6]]
horizon: 30
agents:
  - name: pacer
    start: [7, 3]
    motion: {type: script, moves: UUDD, loop: true}
"""


class UpThenRight:
    """A consistent demonstrator: up while that approaches the waypoint, else right or left."""

    def act(self, world):
        target = world.active_waypoint
        if target[1] > world.robot[1]:
            return "up"
        if target[1] < world.robot[1]:
            return "down"
        return "right" if target[0] > world.robot[0] else "left"


def demonstrations(scenario, policy, starts):
    demos = []
    for start in starts:
        episode = rollout_policy(policy, scenario, start)
        assert episode.success
        demos.append(Demonstration(scenario=scenario, start=start, commands=episode.commands,
                                   source="expert:test"))
    return demos


@pytest.fixture(scope="module")
def room():
    return parse_scenario(ROOM)


@pytest.fixture(scope="module")
def fitted(room):
    demos = demonstrations(room, UpThenRight(), room.starts)
    return BehaviourCloning(random_state=0).fit(demos), demos


def test_learns_a_consistent_demonstrator(room, fitted):
    model, demos = fitted
    agreement = first_command_agreement(model, demos)
    assert agreement.total == sum(len(d.commands) for d in demos)
    assert agreement.rate >= 0.95
    assert model.training_agreement_ == pytest.approx(agreement.rate)
    # Evaluated by the same code as every policy; it drives like its teacher.
    summary = evaluate(model, room)
    assert summary.success_rate == 1.0


def test_acts_only_valid_commands_with_ties_in_command_order(room, fitted):
    model, _ = fitted
    world = rollout_policy(UpThenRight(), room, (0, 0)).worlds()[0]
    scores = model.scores(world)
    assert tuple(scores) == valid_commands(world)
    assert model.act(world) == max(scores, key=scores.get)
    # Equal scores everywhere: the first valid command in COMMANDS order wins.
    flat = BehaviourCloning.from_dict(dict(model.to_dict(), coef=[0.0] * len(model.coef_)))
    assert flat.act(world) == next(c for c in COMMANDS if c in valid_commands(world))


def test_round_trip_acts_identically(tmp_path, room, fitted):
    model, demos = fitted
    path = model.save(tmp_path / "baseline.json")
    assert json.loads(path.read_text())["format"] == "learch-nav/behaviour-cloning"
    loaded = BehaviourCloning.load(path)
    assert np.array_equal(loaded.coef_, model.coef_)
    assert loaded.intercept_ == model.intercept_
    assert loaded.feature_set_ == model.feature_set_
    for demo in demos[:3]:
        for world in demo.worlds()[:-1]:
            assert loaded.scores(world) == model.scores(world)
            assert loaded.act(world) == model.act(world)
    assert not list(tmp_path.glob("*.tmp"))


def test_fit_is_deterministic(room):
    demos = demonstrations(room, UpThenRight(), room.starts[:4])
    a = BehaviourCloning(random_state=3).fit(demos)
    b = BehaviourCloning(random_state=3).fit(demos)
    assert np.array_equal(a.coef_, b.coef_)


def test_explicit_feature_set_is_kept(room):
    demos = demonstrations(room, UpThenRight(), room.starts[:3])
    model = BehaviourCloning(feature_set="window+control").fit(demos)
    assert model.feature_set_ == "window+control"
    with pytest.raises(ValueError, match=re.escape(
            "The 'feature_set' parameter of BehaviourCloning must be a str among {'rays', ")
            + r".*\} or another '\+'-joined combination of feature groups or None\. "
                "Got 'nonsense' instead"):
        BehaviourCloning(feature_set="nonsense").fit(demos)


def test_unfitted_model_refuses_to_act(room):
    with pytest.raises(RuntimeError, match="not fitted"):
        BehaviourCloning().act(rollout_policy(UpThenRight(), room).worlds()[0])


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("not json {", "not valid JSON at line 1"),
        ("[1, 2]", "expected a JSON object"),
        ('{"format": "something-else"}', "format: expected 'learch-nav/behaviour-cloning'"),
        ({"version": 7}, "version: unsupported version 7"),
        ({"feature_set": "x"}, "feature_set: unknown feature set 'x'"),
        ({"coef": []}, "coef: expected a non-empty list of numbers"),
        ({"coef": [1.0]}, "coef: lengths differ"),
        ({"scale": None}, "scale: expected a non-empty list"),
        ({"intercept": "a"}, "intercept: expected a finite number"),
    ],
)
def test_bad_files_are_one_line_user_errors(tmp_path, fitted, content, message):
    """``content``: the file's text, or fields to change in the saved model's document."""
    model, _ = fitted
    if isinstance(content, dict):
        content = json.dumps({**model.to_dict(), **content})
    path = tmp_path / "model.json"
    path.write_text(content)
    with pytest.raises(BaselineError, match=message) as info:
        BehaviourCloning.load(path)
    assert isinstance(info.value, UserError)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path))


def test_missing_file(tmp_path):
    with pytest.raises(BaselineError, match="no such file"):
        BehaviourCloning.load(tmp_path / "absent.json")
