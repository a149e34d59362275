"""The LEARCH learner (docs/design.md §3, paper Algorithm 1): boosting rounds, refinement, learning checks."""

from __future__ import annotations

import dataclasses
import math
import re
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from learn_strategies import random_models, random_worlds

from learch.expert.demonstrator import Demonstrator
from learch.demos.files import Demonstration
from learch.evaluation.episodes import evaluate
from learch.learn.features import FEATURE_SETS, Featurizer, feature_names
from learch.learn.graph import build_graph
from learch.learn.learner import Learch, Plan, act_exhaustive
from learch.learn.model import (IterationRecord, LogCostmap, Round, exact_unit_weights, make_adaboost,
                                rounds_from_adaboost)
from learch.learn.model_file import ModelError
from learch.learn.training_set import TrainingSet, demonstration_instances
from learch.core.scenario import load_scenario, parse_scenario
from learch.learn.search import exhaustive_search, search_graph
from learch.core.world import initial_world, step, valid_commands

FEATURES = "window+control+goal"


@pytest.fixture(scope="module")
def complex_demos():
    scenario = load_scenario("complex")
    return [Demonstrator().demonstrate(scenario, seed=seed) for seed in range(3)]


ROOM = """
    name: recovery-room
    map: |
      ........
      ..#.....
      ..#..#..
      .....#..
      ........
      ...#....
    starts: [[0, 0], [7, 0], [0, 5], [4, 2], [6, 5], [1, 3]]
    waypoints: [[6, 4], [1, 1]]
    horizon: 40
"""


@pytest.fixture(scope="module")
def room():
    return parse_scenario(textwrap.dedent(ROOM), source="room.yaml")


def teacher_costmap(scenario) -> LogCostmap:
    """A known one-step cost: approach the waypoint, preferring right, then up (unique argmins)."""
    names = feature_names(FEATURES, scenario)
    picked = [("goal.approach", 0.5, 4.0), ("control.right", 0.0, 2.0), ("control.up", 0.0, 1.0)]
    weights = np.array([w for _, _, w in picked])
    round_ = Round(
        eta=1.0,
        feature=np.array([names.index(n) for n, _, _ in picked]),
        threshold=np.array([t for _, t, _ in picked]),
        left=np.ones(3), right=-np.ones(3),
        weight=weights / weights.sum(),
    )
    return LogCostmap(1, len(names), (round_,))


def roll(policy, scenario, start) -> Demonstration:
    world, commands = initial_world(scenario, start), []
    while not world.over:
        command = policy.act(world)
        commands.append(command)
        world = step(world, command)
    return Demonstration(scenario, start, tuple(commands), source="expert:teacher")


# --------------------------------------------------------------------------------------------
# h_t: scikit-learn's AdaBoost as plain stumps


def test_adaboost_decision_function_halved_is_the_round_in_minus_one_one():
    rng = np.random.default_rng(0)
    X = rng.integers(-1, 2, size=(300, 12)).astype(np.float32)
    y = np.where(X[:, 0] + 0.5 * X[:, 3] + rng.normal(0, 0.7, 300) > 0, 1, -1)
    ada = make_adaboost(10, random_state=0).fit(X, y)  # the learner's (SAMME) AdaBoost
    decision = ada.decision_function(X)
    round_ = rounds_from_adaboost(ada, eta=1.0)
    h = LogCostmap(1, 12, (round_,)).log_cost(X)
    assert np.allclose(h, decision / 2, atol=1e-12)
    assert h.min() >= -1.0 and h.max() <= 1.0
    assert np.abs(decision).max() > 1.0  # scikit-learn's own scale is [-2, 2]: hence the half
    assert math.isclose(round_.weight.sum(), 1.0)
    scaled = LogCostmap(1, 12, (rounds_from_adaboost(ada, eta=0.5),)).log_cost(X)
    assert np.allclose(scaled, h * 0.5)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_stumps=st.integers(1, 40))
def test_a_round_is_in_minus_one_one_exactly_whatever_the_data(seed, n_stumps):
    # The bound is a property of the conversion, not of one data set or library version: on a
    # row where every stump votes alike, h is the running sum of all the weights.
    rng = np.random.default_rng(seed)
    X = rng.integers(-2, 3, size=(120, 6)).astype(np.float32)
    y = np.where(X[:, 0] + rng.normal(0, 1.0, 120) > 0, 1, -1)
    if len(set(y)) < 2:
        y[0] = -y[0]
    round_ = rounds_from_adaboost(make_adaboost(n_stumps, random_state=0).fit(X, y), eta=1.0)
    assert np.cumsum(round_.weight)[-1] == 1.0
    for sign in (-1.0, 1.0):
        agree = Round(1.0, round_.feature, round_.threshold, np.full(len(round_.weight), sign),
                      np.full(len(round_.weight), sign), round_.weight)
        assert LogCostmap(1, 6, (agree,)).log_cost(X[:3]).tolist() == [sign] * 3
    h = LogCostmap(1, 6, (round_,)).log_cost(X)
    assert h.min() >= -1.0 and h.max() <= 1.0


def test_exact_unit_weights_sum_to_one_on_the_grid_and_move_by_half_a_grid_step_at_most():
    rng = np.random.default_rng(3)
    raw = rng.exponential(size=37) * 1e-3
    weights = exact_unit_weights(raw)
    grid = weights * 2.0**52
    assert np.array_equal(grid, np.round(grid)) and int(grid.sum()) == 2**52
    assert np.abs(weights - raw / raw.sum()).max() <= 2.0**-52
    with pytest.raises(ValueError, match="non-negative"):
        exact_unit_weights([1.0, -1.0])


# --------------------------------------------------------------------------------------------
# Instances


def test_instances_pad_finished_demonstrations(room):
    demo = roll(Learch.from_costmap(teacher_costmap(room), FEATURES), room, room.starts[0])
    assert demo.worlds()[-1].done
    for n in (1, 3):
        instances = demonstration_instances(demo, n)
        assert len(instances) == len(demo)
        assert instances[-1][1] == (demo.commands[-1],) + ("stop",) * (n - 1)
    unfinished = Demonstration(room, room.starts[0], demo.commands[:5])
    assert len(demonstration_instances(unfinished, 3)) == 5 - 3 + 1
    correction = Demonstration(room, room.starts[0], demo.commands, instances_from=4)
    assert len(demonstration_instances(correction, 1)) == len(demo) - 4


# --------------------------------------------------------------------------------------------
# Learning checks


def test_errors_fall_over_iterations(complex_demos):
    model = Learch(n_steps=1, feature_set=FEATURES, n_iter=8).fit(complex_demos)
    history = model.history_
    assert [r.iteration for r in history] == list(range(1, 9))
    assert all(r.updated for r in history)
    untrained = Learch(n_steps=1, feature_set=FEATURES, n_iter=0).fit(complex_demos)
    assert not untrained.history_
    assert history[-1].error_without_loss < history[0].error_without_loss
    assert history[-1].error_without_loss < 0.5


def test_goal_features_lower_the_training_error_on_complex(complex_demos):
    errors = {}
    for feature_set in ("window+control", "window+control+goal"):
        model = Learch(n_steps=1, feature_set=feature_set, n_iter=8).fit(complex_demos)
        errors[feature_set] = model.history_[-1].error_without_loss
    assert errors["window+control+goal"] < errors["window+control"]


def test_the_learner_recovers_a_known_cost(room):
    teacher = Learch.from_costmap(teacher_costmap(room), FEATURES)
    demos = [roll(teacher, room, start) for start in room.starts]
    assert all(d.worlds()[-1].done for d in demos)
    model = Learch(n_steps=1, feature_set=FEATURES, n_iter=30).fit(demos)
    assert min(r.mismatches_without_loss for r in model.history_) == 0
    worlds = [(w, c) for d in demos for w, c in zip(d.worlds(), d.commands)]
    agree = sum(model.act(w) == c for w, c in worlds)
    assert agree >= 0.95 * len(worlds)


def test_a_fully_ambiguous_data_set_is_no_update_and_switches_refinement_on(scenario_from):
    scenario = scenario_from(
        """
        map: |
          ...
        robot: [0, 0]
        waypoints: [[2, 0]]
        commands: [stop]
        """
    )
    demo = Demonstration(scenario, (0, 0), ("stop",) * 6)
    seen = []
    model = Learch(n_steps=2, n_iter=3, refine="auto").fit([demo], callback=seen.append)
    first, second, third = model.history_
    assert seen == model.history_
    assert not first.refined and not first.updated and first.n_pairs == 5
    assert math.isnan(first.classifier_error)
    assert model.refine_active_
    assert second.refined and second.n_pairs == 0 and not second.updated
    assert not model.rounds_
    assert model.act(initial_world(scenario)) == "stop"
    never = Learch(n_steps=1, n_iter=2, refine="never").fit([demo])
    assert not any(r.refined or r.updated for r in never.history_)
    del third


def test_auto_refinement_switches_on_after_a_high_classifier_error(complex_demos):
    model = Learch(n_steps=1, feature_set=FEATURES, n_iter=8, refine="auto",
                   refine_threshold=0.2).fit(complex_demos)
    history = model.history_
    high = next(i for i, r in enumerate(history) if r.classifier_error > 0.2)
    assert not any(r.refined for r in history[:high + 1])
    assert all(r.refined for r in history[high + 1:])
    always = Learch(n_steps=1, feature_set=FEATURES, n_iter=2, refine="always").fit(complex_demos)
    assert all(r.refined for r in always.history_)
    assert all(r.n_pairs < r.n_instances for r in always.history_[1:])


# --------------------------------------------------------------------------------------------
# partial_fit, staged models, determinism


def test_partial_fit_continues_from_the_current_log_costmap(complex_demos):
    model = Learch(n_steps=2, feature_set=FEATURES, n_iter=3).fit(complex_demos[:2])
    rounds = list(model.rounds_)
    instances = model.n_instances_
    seen = []
    model.partial_fit(complex_demos[2:], n_iter=2, callback=seen.append)
    assert [r.iteration for r in model.history_] == [1, 2, 3, 4, 5]
    assert seen == model.history_[3:]
    assert model.rounds_[:3] == rounds
    assert model.n_instances_ > instances == model.history_[2].n_instances
    assert model.history_[-1].n_instances == model.n_instances_


def test_fit_and_partial_fit_in_steps_agree(complex_demos):
    whole = Learch(n_steps=1, feature_set=FEATURES, n_iter=4).fit(complex_demos)
    stepwise = Learch(n_steps=1, feature_set=FEATURES, n_iter=1).fit(complex_demos)
    for _ in range(3):
        stepwise.partial_fit([], n_iter=1)
    assert stepwise.rounds_ == whole.rounds_
    assert [r.error_without_loss for r in stepwise.history_] == [r.error_without_loss for r in whole.history_]


def test_fit_clears_earlier_results(complex_demos):
    model = Learch(n_steps=1, feature_set=FEATURES, n_iter=2).fit(complex_demos)
    model.fit(complex_demos[:1])
    assert len(model.history_) == 2 and len(model.rounds_) == 2
    assert model.n_instances_ == model.history_[0].n_instances


def test_staged_models_are_prefixes(complex_demos):
    model = Learch(n_steps=1, feature_set=FEATURES, n_iter=3).fit(complex_demos)
    staged = list(model.staged_models())
    assert len(staged) == 3
    assert [len(m.rounds_) for m in staged] == [1, 2, 3]
    world = complex_demos[0].worlds()[5]
    assert staged[-1].plan(world) == model.plan(world)
    assert staged[0].rounds_ == model.rounds_[:1]


def test_same_seed_same_model(complex_demos, tmp_path):
    a = Learch(n_steps=2, feature_set=FEATURES, n_iter=3, random_state=7).fit(complex_demos)
    b = Learch(n_steps=2, feature_set=FEATURES, n_iter=3, random_state=7).fit(complex_demos)
    assert a.save(tmp_path / "a.json").read_bytes() == b.save(tmp_path / "b.json").read_bytes()


# --------------------------------------------------------------------------------------------
# Acting


def test_a_model_without_rounds_takes_the_first_valid_command(room):
    model = Learch.from_costmap(LogCostmap(3, len(feature_names(FEATURES, room))), FEATURES)
    world = initial_world(room, (7, 0))  # up, left, stop valid
    assert valid_commands(world)[0] == "up"
    assert model.act(world) == "up"
    unfitted = Learch(n_steps=2)
    assert unfitted.act(world) == "up"
    assert unfitted.plan(world).commands == ("up", "up")


@pytest.mark.parametrize("safety", ["off", "shield"])
@pytest.mark.parametrize("feature_set", [FEATURES, "window+control+goal-geodesic+turn"])
def test_plan_lists_every_candidate_and_act_takes_its_first_command(complex_demos, feature_set,
                                                                    safety):
    model = Learch(n_steps=3, feature_set=feature_set, n_iter=3, safety=safety).fit(complex_demos)
    for world in complex_demos[1].worlds()[:30:6]:
        plan = model.plan(world)
        assert isinstance(plan, Plan)
        assert all(type(c) is str for c in plan.commands)
        assert all(type(c) is str for seq, _ in plan.candidates for c in seq)
        costs = [c for _, c in plan.candidates]
        # the paper's argmin ("off"), or the argmin among the fewest-collision candidates
        allowed = [c for c, hits in zip(costs, plan.collisions) if hits == min(plan.collisions)]
        assert plan.cost == (min(costs) if safety == "off" else min(allowed))
        assert math.isclose(plan.cost, math.exp(plan.log_cost))
        first_best = next(seq for (seq, c), hits in zip(plan.candidates, plan.collisions)
                          if c == plan.cost and (safety == "off" or hits == min(plan.collisions)))
        assert plan.commands == first_best
        assert model.act(world) == plan.commands[0]
        assert set(plan.first_command_costs) == set(valid_commands(world))
        assert act_exhaustive(model, world) == plan.commands[0]
        exhaustive = Learch(**{**model.get_params(), "search": "exhaustive"})
        exhaustive.__dict__.update({k: v for k, v in model.__dict__.items() if k.endswith("_")})
        assert exhaustive.plan(world) == plan


def test_a_model_refuses_a_scenario_with_other_commands(complex_demos):
    model = Learch(n_steps=1, feature_set=FEATURES, n_iter=1).fit(complex_demos)
    corridor = load_scenario("simple-static")
    with pytest.raises(ModelError, match="scenario 'simple-static'"):
        model.act(initial_world(corridor))


# --------------------------------------------------------------------------------------------
# Parameters


def _must_be(name: str, what: str) -> str:
    """The pattern of scikit-learn's parameter-validation message for ``name``."""
    return re.escape(f"The '{name}' parameter of Learch must be {what}")


@pytest.mark.parametrize("params, message", [
    ({"n_steps": 0}, _must_be("n_steps", "an int in the range [1, inf)") + r".*Got 0"),
    ({"n_steps": True}, _must_be("n_steps", "an int in the range [1, inf)") + r".*Got True"),
    ({"n_iter": -1}, _must_be("n_iter", "an int in the range [0, 10000]")),
    ({"n_stumps": 0}, _must_be("n_stumps", "an int in the range [1, 1000]")),
    ({"n_stumps": 1001}, _must_be("n_stumps", "an int in the range [1, 1000]")),
    ({"n_iter": 10**12}, _must_be("n_iter", "an int in the range [0, 10000]")),
    ({"refine": "sometimes"}, _must_be("refine", "a str among {'never', 'always', 'auto'}")),
    ({"loss": "l2"}, _must_be("loss", "a str among {'manhattan', 'zero_one'}")),
    ({"feature_set": "eyes"}, _must_be("feature_set", "a str among {'rays', ")
     + r".*\} or another '\+'-joined combination of feature groups or None\. Got 'eyes'"),
    ({"step_size": 0}, _must_be("step_size", "a float in the range (0.0, 100.0]")),
    ({"step_size": math.inf}, _must_be("step_size", "a float in the range (0.0, 100.0]")),
    ({"step_size": 1e308}, _must_be("step_size", "a float in the range (0.0, 100.0]")),
    ({"step_schedule": "cosine"}, _must_be("step_schedule", "a str among {'constant', 'sqrt'}")),
    ({"refine_threshold": 2}, _must_be("refine_threshold", "a float in the range [0.0, 1.0]")),
    ({"random_state": "seven"}, _must_be("random_state", "an int") + r".* or None"),
    ({"search": "quick"}, _must_be("search", "a str among {'fast', 'exhaustive'}")),
])
def test_fit_validates_parameters(room, params, message):
    model = Learch(**params)  # __init__ only stores
    assert model.get_params()[next(iter(params))] == next(iter(params.values()))
    demo = Demonstration(room, room.starts[0], ("up", "up"))
    with pytest.raises(ValueError, match=message):
        model.fit([demo])
    with pytest.raises(ValueError, match=message):
        model.partial_fit([demo])


def test_partial_fit_validates_its_iteration_count(room):
    demo = Demonstration(room, room.starts[0], ("up", "up"))
    with pytest.raises(ValueError, match=re.escape(
            "The 'n_iter' parameter of Learch.partial_fit must be an int in the range [0, 10000]. "
            "Got -2 instead.")):
        Learch().partial_fit([demo], n_iter=-2)


def test_fit_needs_instances(room):
    with pytest.raises(ValueError, match="no demonstrations"):
        Learch().fit([])
    short = Demonstration(room, room.starts[0], ("up",))
    with pytest.raises(ValueError, match="no training instances"):
        Learch(n_steps=3, feature_set=FEATURES).fit([short])


def test_iteration_records_are_frozen(complex_demos):
    record = Learch(n_steps=1, feature_set=FEATURES, n_iter=1).fit(complex_demos).history_[0]
    assert isinstance(record, IterationRecord)
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'updated'"):
        record.updated = False  # type: ignore[misc]
    assert record.seconds >= 0 and record.n_pairs == record.n_instances


@pytest.mark.parametrize("feature_set", ["window+control+goal-geodesic", "window+control+goal-geodesic+turn"])
def test_cached_training_errors_equal_the_exhaustive_search(complex_demos, feature_set):
    """The training set's cached scores (per edge, plus per-path ``turn`` terms) give the
    errors the reference search gives for the final model."""
    model = Learch(n_steps=3, feature_set=feature_set, n_iter=4).fit(complex_demos[:1])
    costmap, featurizer = model._costmap(complex_demos[0].scenario)
    mismatches = 0
    for world, demo in demonstration_instances(complex_demos[0], 3):
        result = exhaustive_search(world, costmap, featurizer)
        mismatches += result.argmin_first_commands() != {demo[0]}
    assert mismatches == model.history_[-1].mismatches_without_loss


@pytest.mark.parametrize("scenario_name, feature_set, n_steps, loss", [
    ("complex", "window+control+goal-geodesic", 3, "manhattan"),
    ("complex", "window+control+goal-geodesic+turn", 2, "zero_one"),
    ("simple-dynamic", "rays+control+turn", 4, "manhattan"),
    ("gateway-yield", "window+control+goal", 2, "manhattan"),
])
def test_cached_training_set_evaluation_equals_per_instance_search(scenario_name, feature_set,
                                                                    n_steps, loss):
    """The training set's segment-wise ``a*`` and both errors, from cached edge scores, are the
    loss-augmented and plain searches of each instance on its own; a training set built
    afresh from a model's rounds (a loaded model continuing) agrees with the model's history."""
    scenario = load_scenario(scenario_name)
    demos = [Demonstrator(noise=0.2).demonstrate(scenario, seed=seed) for seed in range(2)]
    model = Learch(n_steps=n_steps, feature_set=feature_set, loss=loss, n_iter=4).fit(demos)
    assert sum(r.updated for r in model.history_) >= 2
    featurizer = Featurizer(scenario, feature_set)
    instances = [i for demo in demos for i in demonstration_instances(demo, n_steps)]
    training = TrainingSet(n_steps, featurizer.dim, loss, featurizer.path)
    twice = instances + instances  # every instance repeated: one distinct instance, weight 2
    training.add([w for w, _ in twice], [commands for _, commands in twice],
                 model.rounds_, lambda w: build_graph(w, n_steps, featurizer))
    a_star, with_loss, without_loss = training.evaluate()
    for k, (world, demo) in enumerate(instances):
        i = training.instance_index[k]  # the distinct instance (state, demonstration) it is
        plain = search_graph(build_graph(world, n_steps, featurizer), model.model_)
        augmented = search_graph(build_graph(world, n_steps, featurizer), model.model_,
                                 demo=demo, loss=loss)
        assert a_star[i] - training.starts[training.instance_state[i]] == augmented.best
        assert bool(with_loss[i]) == (augmented.best_sequence[0] != demo[0])
        assert bool(without_loss[i]) == (plain.argmin_first_commands() != {demo[0]})
    last = model.history_[-1]
    weights = training.weights
    assert weights.sum() == len(twice) and np.all(weights % 2 == 0)  # repeats merged
    assert (int(weights[with_loss].sum()), int(weights[without_loss].sum())) == \
        (2 * last.mismatches_with_loss, 2 * last.mismatches_without_loss)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds(), n_steps=st.integers(1, 5),
       feature_set=st.sampled_from(sorted(FEATURE_SETS)), data=st.data())
def test_warm_cache_act_equals_the_exhaustive_search(world, n_steps, feature_set, data):
    """``act`` tick after tick through an episode, its featurizer and agent-layer caches warm
    from the earlier ticks, picks what the exhaustive reference search picks."""
    featurizer = Featurizer(world.scenario, feature_set)
    model = Learch.from_costmap(data.draw(random_models(n_steps, featurizer.dim)), feature_set)
    for _ in range(4):
        if world.over:
            break
        command = model.act(world)
        assert command == act_exhaustive(model, world)
        assert model.act(world) == command  # the same world again, every cache warm
        world = step(world, command)


def teacher_costmap_n(scenario, n_steps: int) -> LogCostmap:
    """A known N-step cost: per step, approach the waypoint, prefer right, then up; finished
    steps are cheap (so the teacher finishes rather than postponing the finish)."""
    names = feature_names(FEATURES, scenario)
    d = len(names)
    picked = [("goal.approach", 0.5, 4.0), ("control.right", 0.0, 2.0), ("control.up", 0.0, 1.0),
              ("done", 0.5, 8.0)]
    weights = np.array([w for _ in range(n_steps) for _, _, w in picked])
    round_ = Round(
        eta=1.0,
        feature=np.array([n * d + names.index(name) for n in range(n_steps) for name, _, _ in picked]),
        threshold=np.array([t for _ in range(n_steps) for _, t, _ in picked]),
        left=np.ones(len(weights)), right=-np.ones(len(weights)),
        weight=weights / weights.sum(),
    )
    return LogCostmap(n_steps, d, (round_,))


def test_the_learner_recovers_a_known_five_step_cost(room):
    teacher = Learch.from_costmap(teacher_costmap_n(room, 5), FEATURES)
    demos = [roll(teacher, room, start) for start in room.starts]
    assert all(d.worlds()[-1].done for d in demos)
    untrained = Learch(n_steps=5, feature_set=FEATURES, n_iter=0).fit(demos)
    model = Learch(n_steps=5, feature_set=FEATURES, n_iter=30).fit(demos)
    worlds = [(w, c) for d in demos for w, c in zip(d.worlds(), d.commands)]
    agree = sum(model.act(w) == c for w, c in worlds)
    assert agree >= 0.95 * len(worlds) > sum(untrained.act(w) == c for w, c in worlds)
    assert model.history_[-1].mismatches_without_loss <= 0.05 * model.n_instances_
    again = [roll(model, room, start) for start in room.starts]
    assert all(d.worlds()[-1].done for d in again)  # its own episodes reach both waypoints
    assert sum(mine.commands == theirs.commands for mine, theirs in zip(again, demos)) >= 4


@pytest.mark.slow
def test_five_steps_change_direction_less_than_one_on_complex():
    """Paper Fig. 8 / docs/design.md §5: with the default settings of the paper's method (no shield),
    N=5 turns far less than N=1."""
    scenario = load_scenario("complex")
    demos = [Demonstrator().demonstrate(scenario, seed=seed) for seed in (1, 2, 3)]
    summaries = {n: evaluate(Learch(n_steps=n, safety="off").fit(demos), scenario) for n in (1, 5)}
    assert summaries[5].direction_changes < 0.5 * summaries[1].direction_changes
    assert summaries[5].success_rate >= summaries[1].success_rate
