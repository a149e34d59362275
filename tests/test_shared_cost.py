"""The step-shared cost (docs/design.md §7): per-step examples, one round replicated over the N steps,
fast == exhaustive for it, with the ``turn`` path dimensions too."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from learn_strategies import random_shared_models, random_worlds

from learch.core.scenario import load_scenario
from learch.expert.demonstrator import Demonstrator
from learch.learn.acting import act_exhaustive
from learch.learn.boosting import example_pairs
from learch.core.world import step
from learch.learn.features import FEATURE_SETS, Featurizer
from learch.learn.learner import Learch
from learch.learn.model import LogCostmap, Round, SharedStepScorer, replicate_round, round_is_shared
from learch.learn import training_set
from learch.learn.graph import build_graph
from learch.learn.search import exhaustive_search, fast_search, search_graph
from learch.learn.training_set import TrainingSet, demonstration_instances, distinct_rows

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
    plus, minus, weights = example_pairs(positive, negative, 2, "shared", refined=False,
                                         weights=np.array([2, 5]))
    assert plus.shape == minus.shape == (4, 2)
    assert weights.tolist() == [2, 2, 5, 5]  # a step pair carries its sequence pair's weight
    plus, minus, weights = example_pairs(positive, negative, 2, "shared", refined=True,
                                         weights=np.array([2, 5]))
    assert plus.tolist() == [[3, 4]] and minus.tolist() == [[0, 0]] and weights.tolist() == [2]
    plus, minus, weights = example_pairs(positive, negative, 2, "indexed", refined=True)
    assert plus.tolist() == [[1, 2, 3, 4]] and weights.tolist() == [1]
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


# --------------------------------------------------------------------------------------------
# The fast path of a step-shared model: one memoised scorer for every depth


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds(), n_steps=st.integers(2, 5), feature_set=st.sampled_from(sorted(FEATURE_SETS)),
       data=st.data())
def test_fast_search_of_a_shared_model_equals_the_exhaustive_search_bit_for_bit(world, n_steps,
                                                                               feature_set, data):
    """The shared scorer's costs are the exhaustive search's, bit for bit, with and without a
    demonstration, and ``act`` (shield on and off, memo cold and warm) picks what it picks."""
    featurizer = Featurizer(world.scenario, feature_set)
    costmap = data.draw(random_shared_models(n_steps, featurizer.dim))
    assert costmap.step_shared == bool(costmap.rounds)
    reference = exhaustive_search(world, costmap, featurizer)
    fast = fast_search(world, costmap, featurizer)
    assert np.array_equal(fast.commands, reference.commands)
    assert np.array_equal(fast.log_costs, reference.log_costs)
    demo = reference.sequence(data.draw(st.integers(0, len(reference.commands) - 1)))
    augmented = fast_search(world, costmap, featurizer, demo=demo)
    assert np.array_equal(augmented.objective, exhaustive_search(world, costmap, featurizer,
                                                                 demo=demo).objective)
    model = Learch.from_costmap(costmap, feature_set)
    for _ in range(3):
        if world.over:
            break
        for safety in ("off", "shield"):
            command = model.act(world, safety=safety)
            assert command == act_exhaustive(model, world, safety)
            assert model.act(world, safety=safety) == command  # the memo warm
        world = step(world, model.act(world))


@settings(max_examples=40, deadline=None)
@given(n_steps=st.integers(1, 4), data=st.data())
def test_the_shared_scorer_is_every_steps_term_and_survives_a_full_memo(n_steps, data):
    step_dim = 6
    costmap = data.draw(random_shared_models(max(n_steps, 2), step_dim))
    rows = np.array(data.draw(st.lists(st.lists(st.integers(-2, 11), min_size=step_dim,
                                                max_size=step_dim), min_size=0, max_size=30)),
                    dtype=np.int8).reshape(-1, step_dim)
    if not costmap.rounds:
        assert not costmap.step_shared
        return
    scorer = costmap.shared_scorer()
    scorer.MEMO_LIMIT = 3  # forces clearing mid-way
    for half in (rows[:15], rows, rows):  # memo cold, partly warm, warm
        values = scorer(half)
        for n in range(costmap.n_steps):
            assert np.array_equal(values, costmap.step_log_costs(half, n))
    path = (1, 4)
    off = costmap.shared_scorer(path)(rows.astype(np.float32))
    assert np.array_equal(off, costmap.step_log_cost_parts(rows, 1, path)[0])


def test_the_shared_scorer_with_more_tests_than_one_machine_word_holds_is_the_fold():
    """Over 64 distinct (dimension, threshold) tests: outcome patterns span two 64-bit words."""
    rng = np.random.default_rng(2)
    k = 200
    round_ = Round(eta=0.7, feature=rng.integers(0, 7, k), threshold=rng.integers(0, 20, k) + 0.5,
                   left=rng.choice([-1.0, 1.0], k), right=rng.choice([-1.0, 1.0], k),
                   weight=rng.random(k) / k)
    costmap = LogCostmap(2, 7, (replicate_round(round_, 2, 7),))
    scorer = costmap.shared_scorer()
    assert len(scorer._dims) > 64
    rows = rng.integers(0, 21, size=(200, 7)).astype(np.int8)
    rows[100:] = rows[:100]  # repeated rows share their pattern
    assert np.array_equal(scorer(rows), costmap.step_log_costs(rows, 1))


def test_step_shared_and_round_is_shared_tell_a_replicated_round_from_an_indexed_one():
    round_ = Round(eta=0.5, feature=np.array([0, 2]), threshold=np.array([0.5, -0.5]),
                   left=np.array([1.0, -1.0]), right=np.array([-1.0, 1.0]),
                   weight=np.array([0.75, 0.25]))
    shared = replicate_round(round_, n_steps=3, step_dim=4)
    assert round_is_shared(shared, 3, 4) and round_is_shared(round_, 1, 4)
    assert not round_is_shared(round_, 3, 4)  # stumps at step 0 only
    assert LogCostmap(3, 4, (shared, shared)).step_shared
    assert not LogCostmap(3, 4, (shared, round_)).step_shared
    assert not LogCostmap(1, 4, (round_,)).step_shared  # one step: the indexed path
    assert not LogCostmap(3, 4).step_shared
    with pytest.raises(ValueError, match="step-shared"):
        LogCostmap(3, 4, (round_,)).shared_scorer()
    empty = SharedStepScorer(np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), np.zeros(0))
    assert empty(np.zeros((2, 4), dtype=np.int8)).tolist() == [0.0, 0.0]


def test_a_saved_shared_model_loads_as_step_shared_and_acts_as_before(complex_demos, tmp_path):
    """The model file keeps the replicated rounds: a loaded shared model takes the shared fast
    path again and acts as the model it was saved from and as the exhaustive search."""
    model = Learch(n_steps=4, n_iter=4, cost="shared").fit(complex_demos)
    loaded = Learch.load(model.save(tmp_path / "shared.json"))
    assert loaded.model_.step_shared and loaded.rounds_ == model.rounds_
    for world in complex_demos[2].worlds()[:30:6]:
        assert loaded.plan(world).candidates == model.plan(world).candidates
        for safety in ("off", "shield"):
            assert loaded.act(world, safety=safety) == act_exhaustive(model, world, safety)


# --------------------------------------------------------------------------------------------
# The training set: distinct rows, one cache for every step while the rounds are shared


def test_distinct_rows_gives_each_row_its_own_index_even_when_hashes_collide(monkeypatch):
    rng = np.random.default_rng(0)
    for dtype, d in ((np.int8, 83), (np.float32, 11), (np.int8, 8), (np.int8, 0)):
        X = rng.integers(-1, 2, size=(300, d)).astype(dtype)
        rows, inverse = distinct_rows(X)
        assert np.array_equal(rows[inverse], X)
        assert len(rows) == len(np.unique(X, axis=0))
    monkeypatch.setattr(training_set, "_row_digest", lambda lanes: np.zeros(len(lanes), np.uint64))
    X = rng.integers(-1, 2, size=(200, 9)).astype(np.int8)
    rows, inverse = distinct_rows(X)
    assert np.array_equal(rows[inverse], X) and len(rows) == len(np.unique(X, axis=0))


@pytest.mark.parametrize("feature_set, n_steps", [("window+control+goal-geodesic", 3),
                                                  (TURN_SET, 2)])
def test_a_shared_training_set_evaluates_as_searching_each_instance(complex_demos, feature_set,
                                                                    n_steps):
    """Shared rounds score every step from one cache; an indexed round afterwards splits the
    cache per step; each time the cached a* and errors are each instance's own searches."""
    demos = complex_demos[:2]
    model = Learch(n_steps=n_steps, n_iter=3, cost="shared", feature_set=feature_set).fit(demos)
    featurizer = Featurizer(demos[0].scenario, feature_set)
    instances = [i for demo in demos for i in demonstration_instances(demo, n_steps)]
    training = TrainingSet(n_steps, featurizer.dim, "manhattan", featurizer.path)
    worlds = [w for w, _ in instances]
    build = lambda w: build_graph(w, n_steps, featurizer)  # noqa: E731
    training.add(worlds[:9], [c for _, c in instances[:9]], model.rounds_[:1], build)
    for round_ in model.rounds_[1:]:
        training.add_round(round_)
    training.add(worlds[9:], [c for _, c in instances[9:]], model.rounds_, build)
    assert training._shared and len(training.rows) < sum(len(r) for r in training.row_of)
    indexed = Round(eta=0.5, feature=np.array([featurizer.dim + 3]), threshold=np.array([0.5]),
                    left=np.array([1.0]), right=np.array([-1.0]), weight=np.array([1.0]))
    for costmap in (model.model_, model.model_.with_round(indexed)):
        if costmap is not model.model_:
            training.add_round(indexed)
            assert not training._shared
        a_star, with_loss, without_loss = training.evaluate()
        for k, (world, demo) in enumerate(instances):
            i = training.instance_index[k]
            plain = search_graph(build_graph(world, n_steps, featurizer), costmap)
            augmented = search_graph(build_graph(world, n_steps, featurizer), costmap, demo=demo)
            assert a_star[i] - training.starts[training.instance_state[i]] == augmented.best
            assert bool(with_loss[i]) == (augmented.best_sequence[0] != demo[0])
            assert bool(without_loss[i]) == (plain.argmin_first_commands() != {demo[0]})
            features = training.sequence_features(np.array([a_star[i]]))
            reference = exhaustive_search(world, costmap, featurizer, demo=demo)
            assert np.array_equal(features[0], reference_features(world, n_steps, featurizer,
                                                                  reference.best))


def reference_features(world, n_steps, featurizer, row):
    from learch.learn.search import enumerate_candidates

    return enumerate_candidates(world, n_steps, featurizer).features[row]


SHARED_FIXTURE = Path(__file__).with_name("shared_cost_model.json")
"""A shared-cost model (N=3, ``turn`` path features) saved before the shared fast paths existed."""
FIXTURE_COMMANDS = ["right", "right", "right", "right", "right", "down", "down", "down", "down",
                    "right", "down", "right", "right", "right", "right"]
FIXTURE_LOG_COSTS = [
    -1.8791312698891132, -2.6268470508563775, -3.2731252979437033, -2.7035904271917843,
    -3.2406364352413775, -2.7829333063751176, -2.456946328950043, -2.7829333063751176,
    -2.943597816225147, -3.133605854114827, -2.615372623099402, -2.169187322304222,
    -2.9227009219973437, -2.5289942591702883, -3.403555239429963]
"""What that model chose and the chosen plans' log-costs, recorded when it was saved."""


def test_an_old_shared_model_file_loads_and_acts_as_it_did():
    model = Learch.load(SHARED_FIXTURE)
    assert model.cost == "shared" and model.model_.step_shared
    scenario = load_scenario("complex")
    worlds = Demonstrator(noise=0.3).demonstrate(scenario, seed=11).worlds()[:60:4]
    for safety in ("off", "shield"):
        assert [model.act(w, safety=safety) for w in worlds] == FIXTURE_COMMANDS
    assert [model.plan(w).log_cost for w in worlds] == FIXTURE_LOG_COSTS  # bit for bit
    featurizer = Featurizer(scenario, model.feature_set_)
    for world in worlds[::5]:
        assert np.array_equal(fast_search(world, model.model_, featurizer).log_costs,
                              exhaustive_search(world, model.model_, featurizer).log_costs)


@settings(max_examples=40, deadline=None)
@given(n_steps=st.integers(1, 4), n_rounds=st.integers(0, 4), seed=st.integers(0, 2**31 - 1))
def test_each_steps_memoised_scorer_of_an_indexed_model_is_that_steps_fold(n_steps, n_rounds, seed):
    """``LogCostmap.step_scorer`` (the fast search's edges, indexed cost included) gives each
    step's term, and its part off the path dimensions, bit for bit, memo cold and warm."""
    rng = np.random.default_rng(seed)
    step_dim, k = 6, 12
    rounds = tuple(Round(eta=float(rng.random()) + 0.1, feature=rng.integers(0, n_steps * step_dim, k),
                         threshold=rng.integers(-2, 10, k) + 0.5, left=rng.choice([-1.0, 1.0], k),
                         right=rng.choice([-1.0, 1.0], k), weight=rng.random(k) / k)
                   for _ in range(n_rounds))
    costmap = LogCostmap(n_steps, step_dim, rounds)
    rows = rng.integers(-2, 12, size=(40, step_dim)).astype(np.int8)
    rows[20:] = rows[:20]
    path = (1, 4)
    for n in range(n_steps):
        for part in (rows[:25], rows, rows):
            assert np.array_equal(costmap.step_scorer(n)(part), costmap.step_log_costs(part, n))
            assert np.array_equal(costmap.step_scorer(n, path)(part),
                                  costmap.step_log_cost_parts(part, n, path)[0])
