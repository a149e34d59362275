"""Distinct rows with their multiplicities as AdaBoost's sample weights (learch.learn.boosting)
against the repeated rows they stand for: the same rounds within floating-point rounding, the
same commands from act(), the same records."""

import functools

import numpy as np
import pytest

import learch.learn.learner as learner_module
from learch.core.scenario import load_scenario
from learch.expert import Demonstrator
from learch.learn.boosting import boost, example_pairs, weighted_rows
from learch.learn.graph import build_graph
from learch.learn.learner import Learch
from learch.learn.training_set import TrainingSet, demonstration_instances


@pytest.fixture(scope="module")
def demos():
    """Noisy demonstrations of ``complex`` from its starts: many instances repeat a state and
    a demonstrated sequence, many steps repeat a step row."""
    scenario = load_scenario("complex")
    expert = Demonstrator("smooth", noise=0.1)
    return [expert.demonstrate(scenario, seed=seed) for seed in range(12)]


@pytest.fixture(scope="module")
def held_out_worlds():
    scenario = load_scenario("complex")
    expert = Demonstrator("smooth", noise=0.3)
    return [w for seed in (101, 102, 103) for w in expert.demonstrate(scenario, seed=seed).worlds()[:-1]]


def test_weighted_rows_hold_each_distinct_example_once_with_its_count():
    rng = np.random.default_rng(5)
    positive = rng.integers(-1, 2, size=(60, 3)).astype(np.int8)
    negative = rng.integers(-1, 2, size=(60, 3)).astype(np.int8)
    weights = rng.integers(1, 4, size=60)
    X, y, sample_weight = weighted_rows(positive, negative, weights)
    assert len(X) < 120 and sample_weight.sum() == 2 * weights.sum()
    expected: dict = {}
    for rows, label in ((positive, 1), (negative, -1)):
        for row, weight in zip(rows.tolist(), weights.tolist()):
            key = (tuple(row), label)
            expected[key] = expected.get(key, 0) + weight
    got = {(tuple(int(v) for v in row), int(label)): float(w)
           for row, label, w in zip(X.tolist(), y.tolist(), sample_weight.tolist())}
    assert got == expected


def assert_rounds_agree(weighted, repeated):
    """The same stumps (features, thresholds, outputs) and step sizes; weights within rounding."""
    assert len(weighted) == len(repeated) > 0
    for a, b in zip(weighted, repeated):
        assert a.eta == b.eta
        assert np.array_equal(a.feature, b.feature)
        assert np.array_equal(a.threshold, b.threshold)
        assert np.array_equal(a.left, b.left) and np.array_equal(a.right, b.right)
        np.testing.assert_allclose(a.weight, b.weight, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("n_steps, cost", [(3, "indexed"), (3, "shared"), (1, "indexed")])
def test_adaboost_on_distinct_weighted_rows_gives_the_round_of_the_repeated_rows(demos, n_steps, cost):
    """Each iteration's example pairs (from the model after 0, 1, 2, ... rounds), boosted as
    distinct weighted rows and as every pair repeated by its count: the same round."""
    model = Learch(n_steps=n_steps, n_iter=4, cost=cost, random_state=3).fit(demos)
    featurizer = model._featurizer(demos[0].scenario)
    instances = [i for demo in model._check_demos(demos)
                 for i in demonstration_instances(demo, n_steps)]
    for k in range(len(model.rounds_)):
        data = TrainingSet(n_steps, featurizer.dim, "manhattan", featurizer.path)
        data.add([w for w, _ in instances], [c for _, c in instances], model.rounds_[:k],
                 lambda w: build_graph(w, n_steps, featurizer))
        a_star, _, _ = data.evaluate()
        pairs = example_pairs(data.sequence_features(a_star), data.sequence_features(data.demo_row),
                              n_steps, cost, refined=False, weights=data.weights)
        assert len(weighted_rows(*pairs)[0]) < 2 * pairs[2].sum()  # some rows repeat
        options = {"n_stumps": 10, "seed": k, "eta": 0.5, "n_steps": n_steps, "cost": cost}
        distinct, error_d, _ = boost(*pairs, **options)
        repeated, error_r, _ = boost(*pairs, distinct=False, **options)
        assert_rounds_agree([distinct], [repeated])
        assert error_d == pytest.approx(error_r, abs=1e-12)


@pytest.mark.parametrize("n_steps", [3, 1])
def test_weighted_distinct_rows_train_the_model_the_repeated_rows_train(
        demos, held_out_worlds, monkeypatch, n_steps):
    """Whole training runs of the step-indexed cost, one boosting distinct weighted rows, one the
    repeated rows: the same rounds within rounding, the same records, the same commands on
    held-out worlds. (The step-shared cost is left out: its loss-augmented argmin has exact
    ties, sequences that are permutations of the same steps, which rounding at the level of
    1e-16 breaks one way or the other; from the iteration where one breaks differently the two
    runs see different data. Its rounds are checked on the same data above.)"""
    weighted = Learch(n_steps=n_steps, n_iter=6, random_state=3).fit(demos)
    assert len(weighted._training.weights) < weighted.n_instances_  # repeats were merged
    monkeypatch.setattr(learner_module, "boost", functools.partial(boost, distinct=False))
    repeated = Learch(n_steps=n_steps, n_iter=6, random_state=3).fit(demos)
    assert_rounds_agree(weighted.rounds_, repeated.rounds_)
    for a, b in zip(weighted.history_, repeated.history_):
        assert (a.mismatches_with_loss, a.mismatches_without_loss, a.n_pairs, a.updated) == \
            (b.mismatches_with_loss, b.mismatches_without_loss, b.n_pairs, b.updated)
        assert a.classifier_error == pytest.approx(b.classifier_error, abs=1e-12)
    worlds = held_out_worlds[::3]
    assert [weighted.act(w) for w in worlds] == [repeated.act(w) for w in worlds]
    assert [weighted.act(w, safety="shield") for w in worlds] == \
        [repeated.act(w, safety="shield") for w in worlds]
