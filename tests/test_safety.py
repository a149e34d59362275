"""Collision-free acting and the features beyond the paper (docs/design.md §7): the ``collision`` and
``goal-route`` groups, the safety shield (fast == exhaustive), the training-time filter."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from learn_strategies import random_models, random_worlds

from learch.core.scenario import load_scenario
from learch.core.world import Agent, World, initial_world, step, valid_commands
from learch.evaluation.episodes import rollout_policy
from learch.expert.demonstrator import Demonstrator
from learch.learn.acting import Plan, act_exhaustive
from learch.learn.features import FEATURE_SETS, Featurizer, feature_names
from learch.learn.graph import build_graph
from learch.learn.learner import Learch
from learch.learn.model import LogCostmap, Round
from learch.learn.search import choose, exhaustive_search, fast_search, search_graph
from learch.learn.training_set import TrainingSet, demonstration_instances

COLLISION_SET = "window+control+goal-geodesic+collision"

WALKER = """
    name: walker
    map: |
      .....
      .....
      .....
    robot: [0, 1]
    waypoints: [[4, 1]]
    horizon: 20
    agents:
      - name: comes-left
        start: [2, 1]
        motion: {type: script, moves: LL}
"""


def collision_bit(world, command, feature_set=COLLISION_SET):
    after = step(world, command)
    names = feature_names(feature_set, world.scenario)
    return Featurizer(world.scenario, feature_set).phi(world, command, after)[names.index("collision")]


# --------------------------------------------------------------------------------------------
# The collision group


def test_collision_bit_marks_the_same_cell_and_a_swap(scenario_from):
    scenario = scenario_from(WALKER)
    world = initial_world(scenario)  # robot (0, 1), the agent at (2, 1) walks left
    assert collision_bit(world, "right") == 1.0  # the robot enters (1, 1) as the agent does
    assert collision_bit(world, "stop") == 0.0
    assert collision_bit(world, "up") == 0.0
    later = step(world, "stop")  # the agent at (1, 1), next to the robot, still walking left
    assert later.agents[0].position == (1, 1)
    assert collision_bit(later, "right") == 1.0  # swapped cells
    assert step(later, "right").collisions == 1
    assert collision_bit(later, "stop") == 1.0  # it walks into the robot
    assert collision_bit(later, "up") == 0.0


def test_collision_bit_is_zero_once_the_episode_is_done(scenario_from):
    scenario = scenario_from(WALKER.replace("waypoints: [[4, 1]]", "waypoints: [[0, 2]]"))
    world = step(initial_world(scenario), "up")
    assert world.done
    standing = World(scenario=scenario, tick=world.tick, robot=(1, 1), agents=world.agents,
                     waypoint_index=1)
    assert collision_bit(standing, "stop") == 0.0  # done: the constant finished vector


# --------------------------------------------------------------------------------------------
# The goal-route group

TRAP = """
    name: mini-trap
    map: |
      .......
      .......
      ##.#.##
      .......
    robot: [2, 2]
    waypoints: [[2, 0]]
    horizon: 30
    agents:
      - name: blocker
        start: [2, 1]
        motion: {type: script, moves: S}
"""


def goal_signs(world, command):
    after = step(world, command)
    out = {}
    for group in ("goal-geodesic", "goal-route"):
        feature_set = f"window+control+{group}"
        names = feature_names(feature_set, world.scenario)
        features = Featurizer(world.scenario, feature_set).phi(world, command, after)
        out[group] = features[names.index(f"{group}.approach")]
    return out


def test_goal_route_goes_around_a_standing_blocker(scenario_from):
    scenario = scenario_from(TRAP)
    world = initial_world(scenario)  # on the wall's gap (2, 1), held; (4, 1) is free
    assert goal_signs(world, "down") == {"goal-geodesic": 1.0, "goal-route": -1.0}
    assert goal_signs(world, "right") == {"goal-geodesic": -1.0, "goal-route": 1.0}
    assert goal_signs(world, "left") == {"goal-geodesic": -1.0, "goal-route": -1.0}


def test_goal_route_equals_goal_geodesic_without_standing_agents(scenario_from):
    scenario = scenario_from(TRAP.replace("moves: S", "moves: RL, loop: true").replace(
        "start: [2, 1]", "start: [0, 3]"))
    world = initial_world(scenario)
    for command in valid_commands(world):
        signs = goal_signs(world, command)
        assert signs["goal-route"] == signs["goal-geodesic"], command


def test_goal_route_cuts_off_the_far_side_behind_every_open_route(scenario_from):
    """Both gaps held: cells below keep the static order, plus W * H (the cache is per set)."""
    scenario = scenario_from(TRAP.replace("""        motion: {type: script, moves: S}
""", """        motion: {type: script, moves: S}
      - name: second
        start: [4, 1]
        motion: {type: script, moves: S}
"""))
    featurizer = Featurizer(scenario, "window+control+goal-route")
    group = featurizer._parts[featurizer.groups.index("goal-route")]
    world = initial_world(scenario)
    dist = group.route_map(0, group.standing_cells(world))
    static = group._static_maps[0]
    assert dist[0, 2] == 0
    assert dist[2, 2] == static[2, 2] + 7 * 4 and dist[1, 2] == static[1, 2] + 28
    assert dist[1, 4] == static[1, 4] + 28 and dist[0, 6] == static[0, 6]  # below: still open
    assert group.route_map(0, group.standing_cells(world)) is dist  # cached


# --------------------------------------------------------------------------------------------
# The shield: fast == exhaustive, and what it chooses


def test_choose_prefers_collision_free_then_fewest_then_cheapest():
    values = np.array([0.5, 0.1, 0.3, 0.3, 0.2])
    assert choose(values, np.array([0, 2, 0, 0, 1]), "off") == 1
    assert choose(values, np.array([0, 2, 0, 0, 1]), "shield") == 2  # first of the cheapest free
    assert choose(values, np.array([3, 2, 1, 1, 2]), "shield") == 2  # fewest: 1, tie by order
    assert choose(np.array([np.inf, np.inf, 1.0]), np.array([0, 0, 1]), "shield") == 0
    with pytest.raises(ValueError, match="unknown safety 'maybe'"):
        choose(values, np.zeros(5), "maybe")


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds(), n_steps=st.integers(1, 5),
       feature_set=st.sampled_from(sorted(FEATURE_SETS)), data=st.data())
def test_shielded_fast_search_equals_the_exhaustive_one(world, n_steps, feature_set, data):
    """Collisions per candidate (graph edges vs simulating with ``step``) and the shield's
    choice agree on random worlds, both kinds of graph (agents that yield or not)."""
    featurizer = Featurizer(world.scenario, feature_set)
    model = data.draw(random_models(n_steps, featurizer.dim))
    reference = exhaustive_search(world, model, featurizer)
    fast = fast_search(world, model, featurizer)
    assert np.array_equal(fast.collisions, reference.collisions)
    assert fast.choice("shield") == reference.choice("shield")
    assert fast.choice("off") == reference.choice("off") == reference.best
    shielded = reference.choice("shield")
    assert reference.collisions[shielded] == reference.collisions.min()
    learner = Learch.from_costmap(model, feature_set, safety="shield")
    assert learner.act(world) == act_exhaustive(learner, world) == reference.sequence(shielded)[0]


def test_the_shield_removes_the_collisions_of_a_policy_on_a_bundled_world():
    """simple-dynamic: a cost-free model always goes up and meets the agent; shielded, not."""
    scenario = load_scenario("simple-dynamic")
    d = Featurizer(scenario, "rays+control").dim
    episodes = {safety: rollout_policy(Learch.from_costmap(LogCostmap(3, d), "rays+control",
                                                           safety=safety), scenario)
                for safety in ("off", "shield")}
    assert episodes["off"].collisions >= 1
    assert episodes["shield"].collisions == 0
    assert episodes["shield"].success


def test_plan_reports_collisions_and_the_shields_choice():
    scenario = load_scenario("simple-dynamic")
    d = Featurizer(scenario, "rays+control").dim
    assert Learch.from_costmap(LogCostmap(1, d), "rays+control").safety == "off"  # the default
    model = Learch.from_costmap(LogCostmap(1, d), "rays+control", safety="shield")
    episode = rollout_policy(Learch.from_costmap(LogCostmap(1, d), "rays+control", safety="off"),
                             scenario)
    worlds = episode.worlds()
    tick = next(t for t in range(len(worlds) - 1) if worlds[t + 1].collisions > worlds[t].collisions)
    world = worlds[tick]
    plan, plain = model.plan(world), model.plan(world, safety="off")
    assert isinstance(plan, Plan) and plan.safety == "shield" and plain.safety == "off"
    assert len(plan.collisions) == len(plan.candidates)
    assert plain.commands == ("up",) and plain.collisions[plain.chosen] == 1 and not plain.shielded
    assert plan.shielded and plan.collisions[plan.chosen] == 0 and plan.cheapest == plain.chosen
    assert plan.commands == plan.candidates[plan.chosen][0] and plan.commands[0] != "up"
    assert model.act(world) == plan.commands[0] and model.act(world, safety="off") == "up"
    with pytest.raises(ValueError, match="unknown safety"):
        model.act(world, safety="sometimes")


# --------------------------------------------------------------------------------------------
# Training-time filter


@pytest.mark.parametrize("scenario_name, n_steps", [("complex", 3), ("gateway-yield", 2)])
def test_the_training_filter_keeps_each_search_to_the_fewest_collisions(scenario_name, n_steps):
    """``train_safety="filter"``: every instance's a* and plain argmin come from its
    fewest-collision candidates, as searching each instance with the shield does."""
    scenario = load_scenario(scenario_name)
    demos = [Demonstrator(noise=0.3).demonstrate(scenario, seed=seed) for seed in range(2)]
    model = Learch(n_steps=n_steps, n_iter=3, train_safety="filter").fit(demos)
    featurizer = Featurizer(scenario, model.feature_set_)
    instances = [i for demo in demos for i in demonstration_instances(demo, n_steps)]
    training = TrainingSet(n_steps, featurizer.dim, "manhattan", featurizer.path, "filter")
    training.add([w for w, _ in instances], [c for _, c in instances], model.rounds_,
                 lambda w: build_graph(w, n_steps, featurizer))
    a_star, with_loss, without_loss = training.evaluate()
    filtered = 0
    for k, (world, demo) in enumerate(instances):
        i = training.instance_index[k]
        augmented = search_graph(build_graph(world, n_steps, featurizer), model.model_, demo=demo)
        plain = search_graph(build_graph(world, n_steps, featurizer), model.model_)
        assert a_star[i] - training.starts[training.instance_state[i]] == augmented.choice("shield")
        filtered += augmented.choice("shield") != augmented.best
        allowed = plain.collisions == plain.collisions.min()
        best = plain.costs[allowed].min()
        firsts = set(plain.commands[allowed & (plain.costs == best), 0].tolist())
        assert bool(without_loss[i]) == (firsts != {int(training.demo_first[i])})
        assert bool(with_loss[i]) == (augmented.sequence(augmented.choice("shield"))[0] != demo[0])
    assert filtered > 0  # the filter changed some a*
    assert model.history_[-1].mismatches_without_loss == int(training.weights[without_loss].sum())


def test_agents_sharing_a_cell_give_equal_route_and_collision_terms(scenario_from):
    """Two agents on one cell, one standing: collision counts see both, goal-route the first."""
    scenario = scenario_from(TRAP.replace("""        motion: {type: script, moves: S}
""", """        motion: {type: script, moves: S}
      - name: passer
        start: [3, 2]
        motion: {type: script, moves: LR, loop: true}
"""))
    world = World(scenario=scenario, tick=0, robot=(2, 3),
                  agents=(Agent(0, (2, 1), "stop"), Agent(1, (2, 2), "left")))
    for feature_set in ("window+control+goal-route+collision", "window+control+goal-route+turn"):
        featurizer = Featurizer(scenario, feature_set)
        features = np.arange(0, 2 * featurizer.dim, 7)
        k = len(features)
        model = LogCostmap(2, featurizer.dim, (Round(
            eta=1.0, feature=features, threshold=np.zeros(k), left=np.ones(k), right=-np.ones(k),
            weight=np.full(k, 1 / k)),))
        fast = fast_search(world, model, featurizer)
        reference = exhaustive_search(world, model, featurizer)
        assert np.array_equal(fast.log_costs, reference.log_costs)
        assert np.array_equal(fast.collisions, reference.collisions)
