"""The step-shared cost (DESIGN §7): per-step examples, one round replicated over the N steps,
fast == exhaustive for it, with the ``turn`` path dimensions too."""

from __future__ import annotations

import numpy as np
import pytest

from learch.core.scenario import load_scenario
from learch.expert.demonstrator import Demonstrator
from learch.learn.acting import act_exhaustive
from learch.learn.boosting import example_pairs
from learch.learn.features import Featurizer
from learch.learn.learner import Learch
from learch.learn.model import LogCostmap, Round, replicate_round
from learch.learn.search import exhaustive_search, fast_search

TURN_SET = "window+control+goal-route+turn"


@pytest.fixture(scope="module")
def complex_demos():
    scenario = load_scenario("complex")
    return [Demonstrator(noise=0.1).demonstrate(scenario, seed=seed) for seed in range(3)]


def test_replicate_round_scores_every_step_alike():
    round_ = Round(eta=0.5, feature=np.array([0, 2]), threshold=np.array([0.5, -0.5]),
                   left=np.array([1.0, -1.0]), right=np.array([-1.0, 1.0]),
                   weight=np.array([0.75, 0.25]))
    shared = replicate_round(round_, n_steps=3, step_dim=4)
    assert shared.feature.tolist() == [0, 2, 4, 6, 8, 10]
    assert shared.weight.sum() == pytest.approx(3.0)  # N per round, not 1
    steps = np.array([[0, 0, 0, 0], [1, 0, 1, 0], [0, 1, -1, 0]], dtype=np.float32)
    single = LogCostmap(1, 4, (round_,)).log_cost(steps)
    sequence = LogCostmap(3, 4, (shared,)).log_cost(steps.reshape(1, -1))
    assert sequence[0] == pytest.approx(single.sum())
    with pytest.raises(ValueError, match="features 0..3"):
        replicate_round(shared, 3, 4)


def test_shared_pairs_are_step_pairs_and_refinement_drops_identical_steps():
    positive = np.array([[1, 2, 3, 4], [5, 6, 7, 8]])  # two sequences of 2 steps of d = 2
    negative = np.array([[1, 2, 0, 0], [5, 6, 7, 8]])
    plus, minus = example_pairs(positive, negative, 2, "shared", refined=False)
    assert plus.shape == minus.shape == (4, 2)
    plus, minus = example_pairs(positive, negative, 2, "shared", refined=True)
    assert plus.tolist() == [[3, 4]] and minus.tolist() == [[0, 0]]
    plus, minus = example_pairs(positive, negative, 2, "indexed", refined=True)
    assert plus.tolist() == [[1, 2, 3, 4]]
    with pytest.raises(ValueError, match="unknown cost"):
        example_pairs(positive, negative, 2, "mixed", refined=True)


def test_one_step_shared_is_the_indexed_cost(complex_demos):
    indexed = Learch(n_steps=1, n_iter=3, cost="indexed").fit(complex_demos)
    shared = Learch(n_steps=1, n_iter=3, cost="shared").fit(complex_demos)
    assert shared.rounds_ == indexed.rounds_


@pytest.mark.parametrize("feature_set", ["window+control+goal-geodesic", TURN_SET])
def test_a_shared_cost_model_is_one_round_per_step_and_fast_equals_exhaustive(complex_demos,
                                                                              feature_set):
    model = Learch(n_steps=3, n_iter=3, cost="shared", feature_set=feature_set).fit(complex_demos)
    d = model.step_dim_
    assert model.rounds_
    for round_ in model.rounds_:
        k = len(round_.feature) // 3
        steps = round_.feature // d
        assert steps.tolist() == [0] * k + [1] * k + [2] * k
        for n in (1, 2):
            assert np.array_equal(round_.feature[n * k:(n + 1) * k] % d, round_.feature[:k])
            assert np.array_equal(round_.threshold[n * k:(n + 1) * k], round_.threshold[:k])
            assert np.array_equal(round_.weight[n * k:(n + 1) * k], round_.weight[:k])
    scenario = complex_demos[0].scenario
    featurizer = Featurizer(scenario, feature_set)
    if feature_set == TURN_SET:
        path = set(featurizer.path_dims)
        assert any(int(f) % d in path for r in model.rounds_ for f in r.feature)
    for world in complex_demos[1].worlds()[:40:8]:
        fast = fast_search(world, model.model_, featurizer)
        reference = exhaustive_search(world, model.model_, featurizer)
        assert np.array_equal(fast.log_costs, reference.log_costs)
        for safety in ("off", "shield"):
            assert model.act(world, safety=safety) == act_exhaustive(model, world, safety)


def test_the_shared_cost_gives_one_cost_to_a_step_wherever_it_falls(complex_demos):
    """The same step at depth 1 or depth 3 adds the same amount to S (the indexed cost need not)."""
    model = Learch(n_steps=3, n_iter=3, cost="shared").fit(complex_demos)
    costmap = model.model_
    rng = np.random.default_rng(0)
    X = rng.integers(-1, 2, size=(50, costmap.step_dim)).astype(np.float32)
    terms = [costmap.step_log_costs(X, n) for n in range(3)]
    assert np.allclose(terms[0], terms[1]) and np.allclose(terms[0], terms[2])
    indexed = Learch(n_steps=3, n_iter=3).fit(complex_demos).model_
    other = [indexed.step_log_costs(X, n) for n in range(3)]
    assert not np.allclose(other[0], other[2])
