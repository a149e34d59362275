"""The policies Compare and Correct offer beyond the paper's (learch_app.policies): LEARCH under the
safety shield and the adaptive policy, their labels, how they are built from the trainer's
snapshots, their plans and provenance, the live figures' avoidable collisions, and a
correction of an adaptive policy going to the model that acted."""

from __future__ import annotations

import dataclasses
import types

import pytest

from app_stubs import StubTrainer

from learch_app import text
from learch_app.episodes.compare import CompareEpisode
from learch_app.episodes.correct import CorrectEpisode, CorrectPhase
from learch_app.errors import AppError
from learch_app.policies import (PolicyKey, PolicyKind, adaptive_key, learch_key, learned_keys,
                          learned_policy, offered_keys)
from learch_app.store import AppState
from learch import load_scenario
from learch.evaluation.episodes import rollout_policy
from learch.learn.learner import Learch
from learch.learn.model import LogCostmap
from learch.learn.features import Featurizer
from learch.policies import Adaptive, LearchPolicy, Planner, PolicySpec

SCENARIO = "simple-dynamic"


def cost_free(n: int) -> Learch:
    """A model whose every plan costs the same: it always goes ``up`` (first valid command),
    into the agent of simple-dynamic unless shielded (tests/test_safety.py)."""
    scenario = load_scenario(SCENARIO)
    d = Featurizer(scenario, "rays+control").dim
    return Learch.from_costmap(LogCostmap(n, d), "rays+control")


@pytest.fixture
def state(tmp_path):
    return AppState(tmp_path / "data", trainer=StubTrainer({1: cost_free(1), 3: cost_free(3)},
                                                            demonstrations=2))


def test_labels_read_back_and_the_offer_follows_the_trained_horizons():
    keys = learned_keys((3, 1))
    assert [k.label for k in keys] == ["LEARCH N=1", "LEARCH N=3", "LEARCH N=1 + shield",
                                       "LEARCH N=3 + shield", "Adaptive N=1/3 + shield"]
    for key in keys + [PolicyKey(PolicyKind.BASELINE), PolicyKey(PolicyKind.DEMONSTRATOR)]:
        assert PolicyKey.parse(key.label) == key
        spec = PolicySpec(**{f.name: getattr(key, f.name) for f in dataclasses.fields(key)})
        assert PolicySpec.parse(spec.label) == spec  # the library's name of the same policy
    labels = [key.label for key in offered_keys()]
    assert len(labels) == len(set(labels)) == 5 + 5 + 10 + 2
    assert all(k.kind is not PolicyKind.ADAPTIVE for k in learned_keys((5,)))
    assert adaptive_key(1, 3).horizons == (1, 3) and adaptive_key(1, 3).learned
    for bad in ("Adaptive N=3/1 + shield", "LEARCH N=6", "LEARCH N=2 + shields", "Adaptive"):
        with pytest.raises(AppError, match="unknown policy"):
            PolicyKey.parse(bad)


def test_policies_are_built_from_snapshots_and_equal_when_the_snapshots_are():
    one, three, newer = cost_free(1), cost_free(3), cost_free(3)
    models = {1: one, 3: three}
    snapshot = models.get
    trained = learned_policy(learch_key(3), snapshot)
    assert trained is three  # as trained: the model itself, acting with its own safety
    shielded = learned_policy(learch_key(3, "shield"), snapshot)
    assert isinstance(shielded, LearchPolicy) and shielded.model is three
    assert shielded.safety == "shield" and three.safety == "off"  # the snapshot is untouched
    assert shielded == learned_policy(learch_key(3, "shield"), snapshot)
    assert shielded != trained
    assert shielded != LearchPolicy(newer, "shield", 3)
    assert all(isinstance(p, Planner) for p in (trained, shielded))
    adaptive = learned_policy(adaptive_key(1, 3), snapshot)
    assert isinstance(adaptive, Adaptive) and (adaptive.low, adaptive.high) == (1, 3)
    assert (adaptive.escape, adaptive.patience, adaptive.safety) == ("progress", 2, "shield")
    assert adaptive == learned_policy(adaptive_key(1, 3), snapshot)
    assert adaptive != learned_policy(adaptive_key(1, 3), {1: one, 3: newer}.get)
    assert learned_policy(adaptive_key(1, 3), {3: three}.get) is None  # N=1 not trained yet
    assert learned_policy(learch_key(2, "shield"), snapshot) is None


def test_compare_shows_the_shield_removing_the_collisions_and_the_avoidable_ones(state):
    compare = CompareEpisode(state, SCENARIO, left=learch_key(1),
                             right=learch_key(1, "shield"))
    while not compare.over:
        compare.step()
    left, right = (side.figures() for side in compare.view().sides)
    assert left.collisions >= 1 and left.avoidable_collisions == left.collisions
    assert right.collisions == 0 and right.avoidable_collisions == 0 and right.done
    summary = compare.summary()
    assert f"| collisions (avoidable) | {left.collisions} ({left.collisions}) | 0 (0) |" \
        in summary
    assert f"{left.collisions} collision(s), {left.collisions} of them avoidable" in summary


def test_the_shielded_and_adaptive_sides_plan_under_the_shield(state):
    compare = CompareEpisode(state, SCENARIO, left=learch_key(3, "shield"),
                             right=adaptive_key(1, 3))
    for _ in range(6):
        compare.step()
    for side in compare.view().sides:
        assert len(side.plans) == len(side.worlds) and side.plans[0] is not None
        for plan, command in zip(side.plans, side.commands):
            assert plan.chosen == command  # the plan drawn is the one the side then took
            assert not any(world.collided for world in plan.worlds)  # shielded: none predicted
        assert side.figures().collisions == 0


def test_adaptive_acts_like_its_rule_in_the_app_as_in_the_library(state):
    """The page's adaptive policy drives exactly as learch's AdaptivePolicy over the same
    models, and its plan's horizon is the one that acts (N=3 while progressing)."""
    from learch.learn.adaptive import AdaptivePolicy

    models = {1: state.trainer.models[1], 3: state.trainer.models[3]}
    reference = rollout_policy(AdaptivePolicy(models, low=1, high=3, patience=2,
                                              escape="progress"), state.scenario(SCENARIO))
    compare = CompareEpisode(state, SCENARIO, left=adaptive_key(1, 3), right=learch_key(1))
    while not compare.view().sides[0].over:
        compare.step()
    side = compare.view().sides[0]
    assert list(side.commands) == list(reference.commands)
    assert len(side.plans[0].commands) == 3


def test_provenance_of_an_adaptive_policy_names_both_models(state):
    compare = CompareEpisode(state, SCENARIO, left=adaptive_key(1, 3), right=learch_key(3,
                                                                                   "shield"))
    lines = text.compare_models(compare.view())
    assert "Adaptive N=1/3 + shield: N=1: 0 iterations on 2 demonstration(s)" in lines
    assert "; N=3: 0 iterations on 2 demonstration(s)" in lines
    assert "LEARCH N=3 + shield: 0 iterations on 2 demonstration(s)" in lines


def test_an_adaptive_correction_retrains_the_model_that_acted(state):
    correct = CorrectEpisode(state, SCENARIO, key=adaptive_key(1, 3))
    correct.step()
    correct.take_over()
    assert correct.corrected_n == 3  # progressing: the high horizon acted
    correct.command("right")
    correct.hand_back()
    assert state.trainer.goal.n == 3
    assert correct.poll() and correct.phase is CorrectPhase.RETRAINED
    assert state.trainer.asked[-1] == 3
    assert "collision(s)" in text.correct_status(correct.view())
    with pytest.raises(AppError, match="only a LEARCH model"):
        correct.set_model(PolicyKey(PolicyKind.BASELINE))


def test_export_names_the_new_policies_with_file_name_characters_only(state):
    from learch_app.tabs.compare import export

    compare = CompareEpisode(state, SCENARIO, left=adaptive_key(1, 3),
                             right=learch_key(3, "shield"))
    compare.step()
    name, _, frames = export(compare.view(), ".gif")
    assert name == f"{SCENARIO}-AdaptiveN13shield-vs-N3shield-1ticks.gif" and frames == 2


def test_the_dropdowns_keep_offering_a_policy_that_is_not_trained():
    """A scenario trained for N=1 only: Compare's default N=5 side and Correct's N=5 model
    stay offered (the page would refuse a value outside its options, and drop the client)."""
    from learch_app.tabs.base import offering, set_options

    offered = [k.label for k in learned_keys((1,))]
    assert offering(offered, "LEARCH N=1", "LEARCH N=5") == (*offered, "LEARCH N=5")
    dropdown = types.SimpleNamespace(options=("LEARCH N=5",), value="LEARCH N=5")
    set_options(dropdown, tuple(offered), "LEARCH N=5")
    assert dropdown.options == (*offered, "LEARCH N=5") and dropdown.value == "LEARCH N=5"


def test_serve_learner_safe_trains_the_collision_free_configuration_apart(tmp_path):
    """``serve --learner safe``: every model the trainer makes has the validated options, and
    the models live in ``models-safe`` (a paper model never continues as a safe one)."""
    from learch_app.server import App, AppSettings
    from learch_app.slots import LEARNERS
    from learch.core.errors import UserError

    app = App(AppSettings(data_dir=tmp_path, learner="safe"))
    assert app.state.models_dir == tmp_path / "models-safe" == app.trainer.models_dir
    assert app.state.learner == "safe"
    learner = app.trainer._make_learner(5, app.trainer.settings)
    params = learner.get_params()
    assert {k: params[k] for k in LEARNERS["safe"]} == LEARNERS["safe"]
    assert text.title("safe") != text.title("paper") and "shield" in text.title("safe")
    paper = App(AppSettings(data_dir=tmp_path / "p"))
    assert paper.state.models_dir == tmp_path / "p" / "models"
    assert paper.trainer._make_learner(5, paper.trainer.settings).get_params()["cost"] == "indexed"
    with pytest.raises(UserError, match="--learner: unknown learner 'fast'"):
        App(AppSettings(data_dir=tmp_path / "q", learner="fast"))
