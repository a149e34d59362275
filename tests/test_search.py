"""Sequence search (docs/design.md §3): the loss of paper eq. 1, and fast == exhaustive on random worlds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from learn_strategies import THRESHOLDS, random_models, random_worlds

from learch.learn.features import FEATURE_SETS, Featurizer
from learch.core.scenario import load_scenario
from learch.learn.graph import build_graph
from learch.learn.model import LogCostmap, Round
from learch.learn.search import exhaustive_search, fast_search, sequence_losses
from learch.core.world import COMMANDS, World, agents_depend_on_robot, initial_world, step, valid_commands

INDEX = {c: i for i, c in enumerate(COMMANDS)}


def as_rows(sequences):
    return np.array([[INDEX[c] for c in s] for s in sequences], dtype=np.int8)


# --------------------------------------------------------------------------------------------
# Loss (paper eq. 1)


def test_manhattan_loss_of_the_papers_example_is_one_sixth(open_room):
    # N = 3, one diagonal divergence: (right, up, up) against the demonstration (up, right, up).
    world = initial_world(open_room)
    featurizer = Featurizer(open_room, "window+control+goal")
    model = LogCostmap(3, featurizer.dim)
    demo = ("up", "right", "up")
    result = exhaustive_search(world, model, featurizer, demo=demo)
    rows = {result.sequence(i): i for i in range(len(result.commands))}
    assert result.losses[rows[("right", "up", "up")]] == pytest.approx(1 / 6)
    assert result.losses[rows[demo]] == 0.0
    # The largest divergence, perpendicular at every step: (2 + 4 + 6) / 12.
    result = exhaustive_search(world, model, featurizer, demo=("up", "up", "up"))
    assert result.losses[rows[("right", "right", "right")]] == pytest.approx(1.0)


def test_manhattan_loss_formula_directly():
    positions = np.array([[[1, 0], [1, 1], [1, 2]], [[0, 1], [1, 1], [1, 2]]])
    commands = as_rows([("right", "up", "up"), ("up", "right", "up")])
    losses = sequence_losses(commands, positions, demo=1, loss="manhattan")
    assert losses.tolist() == [2 / 12, 0.0]


def test_zero_one_loss_is_one_when_sequences_differ():
    commands = as_rows([("up", "up"), ("up", "left"), ("left", "up")])
    positions = np.zeros((3, 2, 2), dtype=np.int64)
    assert sequence_losses(commands, positions, demo=0, loss="zero_one").tolist() == [0.0, 1.0, 1.0]
    with pytest.raises(ValueError, match="unknown loss"):
        sequence_losses(commands, positions, demo=0, loss="l2")


# --------------------------------------------------------------------------------------------
# Candidates and ties


def test_candidates_are_the_valid_sequences_in_lexicographic_order(open_room):
    world = initial_world(open_room)  # (0, 0): up, stop, right valid
    featurizer = Featurizer(open_room, "window+control+goal")
    result = fast_search(world, LogCostmap(2, featurizer.dim), featurizer)
    sequences = [result.sequence(i) for i in range(len(result.commands))]
    assert sequences[:4] == [("up", "up"), ("up", "stop"), ("up", "right"), ("up", "down")]
    assert sequences == sorted(sequences, key=lambda s: [INDEX[c] for c in s])
    assert len(sequences) == len(set(sequences)) == 4 + 3 + 4  # after up, stop, right
    assert result.best_sequence == ("up", "up")  # all costs 1: the first in order wins


def test_sequences_pad_with_stop_after_the_last_waypoint(open_room):
    world = World(scenario=open_room, tick=0, robot=(3, 4))
    featurizer = Featurizer(open_room, "window+control+goal")
    result = fast_search(world, LogCostmap(3, featurizer.dim), featurizer)
    finishing = [result.sequence(i) for i in range(len(result.commands))
                 if result.sequence(i)[0] == "right"]
    assert finishing == [("right", "stop", "stop")]


def test_demo_must_be_a_candidate(open_room):
    featurizer = Featurizer(open_room, "window+control+goal")
    with pytest.raises(ValueError, match="not a valid candidate"):
        fast_search(initial_world(open_room), LogCostmap(1, featurizer.dim), featurizer, demo=("left",))


def test_the_graph_merges_equal_states(open_room):
    world = World(scenario=open_room, tick=0, robot=(2, 2))
    featurizer = Featurizer(open_room, "window+control+goal")
    graph = build_graph(world, 3, featurizer)
    assert len(graph.paths) == 5 ** 3 - 4  # up-up-up, left-left-left, ... leave the room
    assert len(graph.features[1]) == 5 * 5
    # Depth-2 nodes are merged (up-left and left-up meet), so depth-3 edges are fewer than paths.
    assert len(graph.features[2]) < len(graph.paths)


# --------------------------------------------------------------------------------------------
# fast == exhaustive on random worlds and random models


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds(), n_steps=st.integers(1, 5), feature_set=st.sampled_from(sorted(FEATURE_SETS)),
       data=st.data())
def test_fast_search_equals_exhaustive_search(world, n_steps, feature_set, data):
    featurizer = Featurizer(world.scenario, feature_set)
    model = data.draw(random_models(n_steps, featurizer.dim))
    reference = exhaustive_search(world, model, featurizer)
    fast = fast_search(world, model, featurizer)
    assert np.array_equal(fast.commands, reference.commands)
    assert np.array_equal(fast.positions, reference.positions)
    assert np.allclose(fast.costs, reference.costs, rtol=1e-12, atol=0)
    assert fast.best == reference.best
    assert fast.argmin_first_commands() == reference.argmin_first_commands()
    assert np.array_equal(fast.collisions, reference.collisions)  # the shield's counts
    assert fast.choice("shield") == reference.choice("shield")
    # Loss-augmented, against a random candidate as the demonstration.
    demo = reference.sequence(data.draw(st.integers(0, len(reference.commands) - 1)))
    loss = data.draw(st.sampled_from(["manhattan", "zero_one"]))
    reference = exhaustive_search(world, model, featurizer, demo=demo, loss=loss)
    fast = fast_search(world, model, featurizer, demo=demo, loss=loss)
    assert np.array_equal(fast.losses, reference.losses)
    assert np.allclose(fast.objective, reference.objective, rtol=1e-12, atol=1e-15)
    assert fast.best == reference.best


@pytest.mark.parametrize("name,feature_set", [
    ("complex", "window+control+goal"), ("gateway-yield", "window+control+goal"),
    ("simple-dynamic", "rays+control"), ("complex", "window+control+goal-geodesic+turn"),
    ("gateway-yield", "window+control+goal-geodesic+turn"), ("simple-dynamic", "rays+control+turn")])
def test_fast_equals_exhaustive_on_bundled_worlds_at_five_steps(name, feature_set):
    scenario = load_scenario(name)
    featurizer = Featurizer(scenario, feature_set)
    rng = np.random.default_rng(0)
    world = initial_world(scenario)
    for _ in range(5):
        world = step(world, valid_commands(world)[rng.integers(len(valid_commands(world)))])
    n_steps, d = 5, featurizer.dim
    model = LogCostmap(n_steps, d, tuple(
        Round(eta=1.0, feature=rng.integers(0, n_steps * d, 10), threshold=rng.choice(THRESHOLDS, 10),
              left=rng.choice([-1.0, 1.0], 10), right=rng.choice([-1.0, 1.0], 10),
              weight=np.full(10, 0.1))
        for _ in range(6)))
    assert agents_depend_on_robot(scenario) == (name == "gateway-yield")
    reference = exhaustive_search(world, model, featurizer)
    fast = fast_search(world, model, featurizer)
    assert np.array_equal(fast.commands, reference.commands)
    assert np.array_equal(fast.log_costs, reference.log_costs)
    assert fast.best == reference.best


def test_turn_stumps_are_scored_per_path():
    """A cost on ``turn.change`` alone: the cheapest sequences keep one direction."""
    scenario = load_scenario("complex")
    featurizer = Featurizer(scenario, "window+control+goal-geodesic+turn")
    n_steps, d = 3, featurizer.dim
    change = featurizer.names.index("turn.change")
    startstop = featurizer.names.index("turn.startstop")
    features = [n * d + change for n in range(n_steps)] + [n * d + startstop for n in range(n_steps)]
    model = LogCostmap(n_steps, d, (Round(
        eta=1.0, feature=np.array(features), threshold=np.zeros(len(features)),
        left=-np.ones(len(features)), right=np.ones(len(features)),
        weight=np.full(len(features), 1 / len(features))),))
    world = step(initial_world(scenario), "up")
    result = fast_search(world, model, featurizer)
    reference = exhaustive_search(world, model, featurizer)
    assert np.array_equal(result.log_costs, reference.log_costs)
    cheapest = {result.sequence(row) for row in np.flatnonzero(result.log_costs == result.log_costs.min())}
    assert cheapest == {("up", "up", "up")}
