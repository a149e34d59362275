"""A path group beside ``turn`` carries its own values through the fast search, the training
set and the sequence features (the path-feature interface, not ``turn``'s numbers)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from learn_strategies import random_models, random_shared_models, random_worlds

from learch import Demonstrator, Learch
from learch.core.scenario import load_scenario
from learch.core.world import COMMANDS, DELTAS
from learch.learn.command_index import NO_COMMAND, STOP
from learch.learn.feature_groups import FEATURE_GROUPS, TURN_TABLE, PathGroup, register
from learch.learn.features import Featurizer
from learch.learn.graph import build_graph, sequence_features
from learch.learn.model import LogCostmap, Round
from learch.learn.search import enumerate_candidates, exhaustive_search, fast_search
from learch.learn.training_set import TrainingSet, demonstration_instances

FEATURE_SET = "window+control+repeat+goal+turn"
"""The new group between two state groups, ``turn`` after: the path dimensions are apart."""


class Repeat(PathGroup):
    """Test group: 3 when the command repeats the previous move, 2 when it reverses it, else 0
    (values ``turn`` never takes), and whether the previous command was ``stop``."""

    name = "repeat"

    @classmethod
    def names(cls, scenario):
        return ["repeat.kind", "repeat.after-stop"]

    @classmethod
    def path_table(cls):
        table = np.zeros((NO_COMMAND + 1, len(COMMANDS), 2), dtype=np.int8)
        for p in range(NO_COMMAND + 1):
            for c, command in enumerate(COMMANDS):
                moving = p not in (STOP, NO_COMMAND) and c != STOP
                back = moving and DELTAS[COMMANDS[p]] == tuple(-v for v in DELTAS[command])
                table[p, c] = (3 if moving and p == c else 2 if back else 0, int(p == STOP))
        return table


@pytest.fixture(scope="module", autouse=True)
def repeat_group():
    register(Repeat)
    yield
    FEATURE_GROUPS.pop("repeat")


def test_the_featurizer_holds_every_path_groups_values_by_code():
    featurizer = Featurizer(load_scenario("complex"), FEATURE_SET)
    names = featurizer.names
    path = featurizer.path
    assert [names[d] for d in path.dims] == ["repeat.kind", "repeat.after-stop", "turn.change",
                                             "turn.startstop"]
    assert path.dims != tuple(range(path.dims[0], path.dims[0] + 4))  # goal lies between
    joined = np.concatenate([Repeat.path_table(), TURN_TABLE], axis=2)
    for p in range(NO_COMMAND + 1):
        for c in range(len(COMMANDS)):
            assert path.vectors[path.code_table[p, c]].tolist() == joined[p, c].tolist()
    assert not path.vectors[path.done_code].any()
    assert {tuple(v) for v in path.vectors} == {tuple(v) for v in joined.reshape(-1, 4)} | {(0,) * 4}


def test_graph_sequence_features_equal_the_reference_with_two_path_groups():
    for name in ("complex", "gateway-yield"):  # agents fixed, and agents that yield
        scenario = load_scenario(name)
        featurizer = Featurizer(scenario, FEATURE_SET)
        world = Demonstrator().demonstrate(scenario, seed=0).worlds()[3]  # moving already
        assert world.last_command is not None and not world.done
        graph = build_graph(world, 3, featurizer)
        rows = np.arange(graph.n_candidates)
        got = sequence_features(graph.parents, graph.edges, graph.features, rows,
                                graph.path_codes, graph.path)
        expected = enumerate_candidates(world, 3, featurizer)
        assert np.array_equal(graph.path_commands(), expected.commands)
        assert np.array_equal(got.astype(np.float32), expected.features), name
        kinds = got[:, [n * featurizer.dim + featurizer.names.index("repeat.kind")
                        for n in range(3)]]
        assert {0, 2, 3} <= set(np.unique(kinds).tolist())  # the group's own values


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds(), n_steps=st.integers(1, 4), shared=st.booleans(), data=st.data())
def test_fast_search_scores_a_new_path_group_as_the_exhaustive_search(world, n_steps, shared,
                                                                      data):
    featurizer = Featurizer(world.scenario, FEATURE_SET)
    d = featurizer.dim
    drawn = data.draw((random_shared_models if shared else random_models)(n_steps, d))
    kind = featurizer.names.index("repeat.kind")
    after_stop = featurizer.names.index("repeat.after-stop")
    on_repeat = Round(  # stumps on the new group at every step, so it always counts
        eta=1.0, feature=np.array([n * d + j for n in range(n_steps) for j in (kind, after_stop)]),
        threshold=np.array([2.5, 0.5] * n_steps), left=np.array([-1.0, -1.0] * n_steps),
        right=np.array([1.0, 1.0] * n_steps), weight=np.full(2 * n_steps, 1 / (2 * n_steps)))
    model = LogCostmap(n_steps, d, (on_repeat,) + drawn.rounds)
    fast = fast_search(world, model, featurizer)
    reference = exhaustive_search(world, model, featurizer)
    assert np.array_equal(fast.commands, reference.commands)
    assert np.allclose(fast.log_costs, reference.log_costs, rtol=0, atol=1e-9)
    assert fast.argmin_first_commands() == reference.argmin_first_commands()


def test_the_training_sets_cached_searches_with_a_new_path_group_are_the_exhaustive_ones():
    """Its ``a*`` and both errors per instance, from cached edge and path values, are the
    reference searches' on full feature vectors, for a model whose stumps use the new group."""
    scenario = load_scenario("simple-dynamic")
    demos = [Demonstrator(noise=0.2).demonstrate(scenario, seed=seed) for seed in range(2)]
    model = Learch(n_steps=3, feature_set=FEATURE_SET, n_iter=4).fit(demos)
    costmap, featurizer = model._costmap(scenario)
    used = {featurizer.names[int(f) % featurizer.dim] for r in model.rounds_ for f in r.feature}
    assert "repeat.kind" in used
    instances = [i for demo in demos for i in demonstration_instances(demo, 3)]
    training = TrainingSet(3, featurizer.dim, "manhattan", featurizer.path)
    training.add([build_graph(w, 3, featurizer) for w, _ in instances],
                 [commands for _, commands in instances], model.rounds_)
    a_star, with_loss, without_loss = training.evaluate()
    for i, (world, demo) in enumerate(instances):
        plain = exhaustive_search(world, costmap, featurizer)
        augmented = exhaustive_search(world, costmap, featurizer, demo=demo)
        assert a_star[i] - training.starts[i] == augmented.best
        assert bool(with_loss[i]) == (augmented.best_sequence[0] != demo[0])
        assert bool(without_loss[i]) == (plain.argmin_first_commands() != {demo[0]})
    assert int(without_loss.sum()) == model.history_[-1].mismatches_without_loss
