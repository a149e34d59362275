"""Policies by name (learch.policies): the spec's text form read back, the presets, one build
for every kind, and the shield applied at the call, never to the model."""

from __future__ import annotations

import dataclasses

import pytest

from learch import Demonstrator, load_scenario
from learch.core.world import initial_world, rollout, valid_commands
from learch.evaluation.episodes import rollout_policy
from learch.learn.adaptive import AdaptivePolicy
from learch.learn.baseline import BehaviourCloning
from learch.learn.features import Featurizer
from learch.learn.learner import Learch
from learch.learn.model import LogCostmap
from learch.policies import (PAPER, PRESETS, SAFE, SAFE_ADAPTIVE, Adaptive, LearchPolicy,
                             MissingModel, Planner, PolicyKind, PolicySpec, SpecError, build)

SCENARIO = "simple-dynamic"

NAMES = ["learch:1", "learch:5,shield", "learch:3,off,cost=shared,n_iter=2",
         "learch:2,feature_set=window+control+goal-route+turn,random_state=none,step_size=0.5",
         "adaptive", "adaptive,rule=low", "adaptive:1/5,shield", "adaptive:2/4,off,patience=3",
         "adaptive:1/5,shield,rule=low,patience=2,cost=shared", "baseline", "baseline,C=0.5",
         "demonstrator", "demonstrator:lining", "demonstrator:direct"]


@pytest.mark.parametrize("name", NAMES)
def test_a_label_reads_back_to_its_spec_and_is_canonical(name):
    spec = PolicySpec.parse(name)
    assert PolicySpec.parse(spec.label) == spec
    assert spec.label == name  # the names above are written canonically
    assert hash(PolicySpec.parse(name)) == hash(spec)


def test_parse_reads_settings_into_their_fields():
    spec = PolicySpec.parse("adaptive:1/5,shield,rule=low,patience=3,cost=shared")
    assert (spec.kind, spec.low, spec.n, spec.safety) == (PolicyKind.ADAPTIVE, 1, 5, "shield")
    assert (spec.rule, spec.patience, spec.options) == ("low", 3, (("cost", "shared"),))
    assert spec.horizons == (1, 5) and spec.learned
    learch = PolicySpec.parse("learch:3,n_iter=2,random_state=none,step_size=0.5")
    assert dict(learch.options) == {"n_iter": 2, "random_state": None, "step_size": 0.5}
    assert learch.learner_params() == dict(learch.options)  # no safety set: none passed


def test_defaults_are_filled_in_and_left_out_of_the_label():
    assert PolicySpec.parse("adaptive:low") == PolicySpec.parse("adaptive,rule=low")
    assert PolicySpec.parse("adaptive,rule=progress,patience=2") == PolicySpec.parse("adaptive")
    assert PolicySpec.parse("adaptive").patience == 2
    assert PolicySpec.parse("adaptive:low").patience == 8
    assert PolicySpec.parse("demonstrator:smooth").label == "demonstrator"
    assert PolicySpec(PolicyKind.LEARCH, 3, options={"n_iter": 2, "cost": "shared"}).label == \
        "learch:3,cost=shared,n_iter=2"
    assert PolicySpec("baseline") == PolicySpec(PolicyKind.BASELINE)


@pytest.mark.parametrize("text, words", [
    ("", "expected a policy name"),
    ("oracle", "unknown kind 'oracle'"),
    ("learch", "N: give the number of steps"),
    ("learch:0", "N: expected a whole number of at least 1"),
    ("learch:two", "got 'two'"),
    ("learch:5,shield,off", "once each"),
    ("learch:5,sheild", "expected shield, off or key=value"),
    ("learch:5,n_itr=3", "n_itr: not a learner option"),
    ("learch:5,n_steps=3", "n_steps: not a learner option"),
    ("learch:5,safety=shield", "safety: not a learner option"),
    ("learch:5,rule=low", "rule: not a setting of this kind"),
    ("adaptive:3/1", "the low N must be below the high one"),
    ("adaptive:1/5,rule=up", "unknown rule 'up'"),
    ("adaptive,patience=0", "patience: expected a whole number"),
    ("baseline,shield", "safety: not a setting of this kind"),
    ("baseline:3", "takes no argument"),
    ("demonstrator:fast", "unknown style 'fast'"),
    ("demonstrator,n_iter=3", "the demonstrator policy takes none"),
])
def test_a_bad_name_is_one_line_naming_the_part(text, words):
    with pytest.raises(SpecError) as caught:
        PolicySpec.parse(text)
    message = str(caught.value)
    assert words in message and "\n" not in message
    if text:
        assert message.startswith(f"policy {text!r}: ")


def test_presets_are_named_and_read_back():
    assert PRESETS == {"paper": PAPER, "safe": SAFE, "safe-adaptive": SAFE_ADAPTIVE}
    for name, spec in PRESETS.items():
        assert PolicySpec.parse(name) == spec == PolicySpec.parse(spec.label)
    assert PAPER.learner_params() == {"safety": "off"}
    params = Learch(**PAPER.learner_params()).get_params()
    assert params == Learch().get_params()  # the paper's method is Learch's defaults
    assert SAFE.learner_params() == {"cost": "shared", "safety": "shield",
                                     "feature_set": "window+control+goal-route+turn"}
    assert (SAFE_ADAPTIVE.horizons, SAFE_ADAPTIVE.rule, SAFE_ADAPTIVE.options) == (
        (1, 5), "progress", SAFE.options)


def test_the_app_and_the_reproduction_take_the_safe_preset_from_one_place():
    from learch_app.slots import LEARNERS
    from learch.repro.beyond_run import CANDIDATES, HELDOUT_POLICIES, PROGRESS

    assert LEARNERS["safe"] == SAFE.learner_params()
    assert SAFE in CANDIDATES.values() and CANDIDATES[PROGRESS] == SAFE_ADAPTIVE
    assert PAPER in HELDOUT_POLICIES.values()


# --------------------------------------------------------------------------------------------
# build


def cost_free(n: int) -> Learch:
    """A model whose every plan costs the same: it goes ``up`` (the first valid command),
    into simple-dynamic's agent unless shielded (tests/test_safety.py)."""
    d = Featurizer(load_scenario(SCENARIO), "rays+control").dim
    return Learch.from_costmap(LogCostmap(n, d), "rays+control")


@pytest.fixture(scope="module")
def demos():
    scenario = load_scenario(SCENARIO)
    return [Demonstrator("direct").demonstrate(scenario, seed=s) for s in range(2)]


def test_build_learch_from_a_model_applies_the_safety_at_the_call_only():
    scenario = load_scenario(SCENARIO)
    model = cost_free(1)
    as_trained = build("learch:1", models={1: model})
    assert as_trained is model  # nothing to apply
    shielded = build("learch:1,shield", models={1: model})
    assert isinstance(shielded, LearchPolicy) and isinstance(shielded, Planner)
    assert shielded.model is model and model.safety == "off"  # the model is not changed
    plain, safe = rollout_policy(as_trained, scenario), rollout_policy(shielded, scenario)
    assert plain.collisions >= 1 and safe.collisions == 0
    worlds = rollout(initial_world(scenario), safe.commands)
    assert [shielded.act(w) for w in worlds[:-1]] == [
        model.act(w, safety="shield") for w in worlds[:-1]]
    assert shielded.plan(worlds[0]).safety == "shield"
    assert shielded == build("learch:1,shield", models={1: model}) != LearchPolicy(
        cost_free(1), "shield", 1)
    assert build("learch:1,shield", models={1: model}.get) == shielded  # N -> model function


def test_build_learch_trains_on_demonstrations_with_the_spec_options(demos):
    policy = build("learch:2,shield,n_iter=2,cost=shared", demos=demos)
    model = policy.model
    assert (model.n_steps, model.n_iter, model.cost, model.safety) == (2, 2, "shared", "off")
    assert len(model.history_) == 2 and policy.safety == "shield"


def test_build_adaptive_from_models_or_a_function_of_n():
    models = {1: cost_free(1), 3: cost_free(3)}
    policy = build("adaptive:1/3,shield", models=models.get)
    assert isinstance(policy, Adaptive) and isinstance(policy, AdaptivePolicy)
    assert isinstance(policy, Planner)
    assert (policy.low, policy.high, policy.escape, policy.patience, policy.safety) == (
        1, 3, "progress", 2, "shield")
    assert policy == build("adaptive:1/3,shield", models=models)
    assert policy != build("adaptive:1/3,shield,patience=3", models=models)
    from_mapping = build("adaptive,rule=low", models={**models, 2: cost_free(2)})
    assert (from_mapping.low, from_mapping.high, sorted(from_mapping.models)) == (1, 3, [1, 2, 3])
    with pytest.raises(MissingModel, match="at least two values of N"):
        build("adaptive", models={1: models[1]})
    with pytest.raises(MissingModel, match="no model for N=3"):
        build("adaptive:1/3", models={1: models[1]})
    world = initial_world(load_scenario(SCENARIO))
    assert policy.act(world) in valid_commands(world)
    assert policy.plan(world).safety == "shield"


def test_build_adaptive_trains_one_model_per_n(demos):
    policy = build(dataclasses.replace(PolicySpec.parse("adaptive:1/2,n_iter=1")), demos=demos)
    assert sorted(policy.models) == [1, 2]
    assert [m.n_steps for m in policy.models.values()] == [1, 2]
    assert all(m.n_iter == 1 for m in policy.models.values())


def test_build_baseline_and_demonstrator(demos):
    fitted = build("baseline,C=0.5", demos=demos)
    assert isinstance(fitted, BehaviourCloning) and fitted.C == 0.5
    assert not isinstance(fitted, Planner)
    assert build("baseline", models={1: fitted}) is fitted
    expert = build("demonstrator:lining")
    assert isinstance(expert, Demonstrator) and expert.style == "lining"
    assert not isinstance(expert, Planner)  # its plan is the expert's, not an N-step one
    with pytest.raises(MissingModel, match="give models or demonstrations"):
        build("baseline")


def test_build_names_a_missing_model():
    with pytest.raises(MissingModel, match=r"policy learch:5: no model for N=5"):
        build(PolicySpec(PolicyKind.LEARCH, 5), models={1: cost_free(1)})
