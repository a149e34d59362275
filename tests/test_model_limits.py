"""Bounded model files (docs/models.md): absurd sizes and values, each refused with one short
line naming the file and the field, through the CLI (``eval --model``: exit status 2).

The files are made here from good seeds (:data:`fuzzing.ABSURD_LEARCH`,
:data:`fuzzing.ABSURD_BASELINE`; the fuzz runner draws from the same tables). Their time and
memory are measured by ``scripts/model_refusals.py``, not here (no timed assertions).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import yaml

import fuzzing
from learch.cli import main
from learch.core.errors import SHORT
from learch.core.limits import MAX_LOG_COST
from learch.core.scenario import load_scenario
from learch.core.world import initial_world, valid_commands
from learch.learn import Learch
from learch.learn import model_limits
from learch.learn.features import Featurizer
from learch.learn.model import LogCostmap, Round
from learch.learn.model_limits import ModelLimitReached, log_cost_range
from learch.learn.search import fast_search
from learch.sweep import SpecError, load_spec

LONGEST_LINE = 400
"""A refusal names the file, the field and a short value: a few hundred characters at most."""


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    return fuzzing.LOADERS["model"].seeds(tmp_path_factory.mktemp("seeds"))


def refusal(capsys, path) -> str:
    code = main(["eval", "--model", str(path), "--scenario", "simple-dynamic", "--episodes", "1"])
    captured = capsys.readouterr()
    assert code == 2, captured.err[:500]
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err[:2000]
    return lines[0]


CASES = [name for name, _, _ in fuzzing.ABSURD_LEARCH + fuzzing.ABSURD_BASELINE]


@pytest.mark.parametrize("name", CASES)
def test_an_absurd_model_file_is_refused_in_one_short_line(seeds, tmp_path, capsys, name):
    data, field = fuzzing.absurd_model(seeds, name)
    path = tmp_path / "absurd.json"
    path.write_bytes(data)
    line = refusal(capsys, path)
    assert line.startswith(f"learch-nav: error: {path}: ") and field in line, line
    assert len(line) <= LONGEST_LINE + len(str(path)), line[:500]


def test_every_absurd_case_starts_from_a_file_that_loads(seeds, tmp_path):
    """The refusals above are the edits' doing: the seeds themselves load."""
    from learch.commands.common import load_model

    for i, seed in enumerate(seeds):
        (tmp_path / f"{i}.json").write_bytes(seed)
        assert load_model(tmp_path / f"{i}.json") is not None


def test_a_long_value_is_quoted_as_a_short_prefix(seeds, tmp_path, capsys):
    data, _ = fuzzing.absurd_model(seeds, "a 5 MB version")
    path = tmp_path / "m.json"
    path.write_bytes(data)
    line = refusal(capsys, path)
    assert "'vvvv" in line and "v" * (SHORT + 1) not in line


# --------------------------------------------------------------------------------------------
# Costs that cannot overflow


def _random_rounds(rng, n_steps, step_dim, count):
    rounds = []
    for _ in range(count):
        k = int(rng.integers(1, 6))
        rounds.append(Round(eta=float(rng.uniform(0.1, 3)),
                            feature=rng.integers(0, n_steps * step_dim, k),
                            threshold=rng.choice([-1.0, 0.0, 0.5, 2.0], k),
                            left=rng.choice([-1.0, 1.0], k), right=rng.choice([-1.0, 1.0], k),
                            weight=rng.dirichlet(np.ones(k))))
    return rounds


def test_the_log_cost_range_is_exact_over_all_feature_vectors():
    """Against every feature vector on a grid through all thresholds (and between them)."""
    rng = np.random.default_rng(7)
    grid = [-5.0, -1.0, -0.5, 0.0, 0.25, 0.5, 1.0, 2.0, 3.0]
    vectors = np.array(list(itertools.product(grid, repeat=4)))
    for _ in range(200):
        rounds = _random_rounds(rng, 2, 2, int(rng.integers(1, 5)))
        S = LogCostmap(2, 2, tuple(rounds)).log_cost(vectors)
        low, high = log_cost_range(rounds)
        assert math.isclose(S.min(), low, abs_tol=1e-9) and math.isclose(S.max(), high, abs_tol=1e-9)


def test_a_model_at_the_log_cost_limit_acts_with_finite_costs(tmp_path):
    """Stumps all pushing one way, S exactly MAX_LOG_COST: loaded, it acts, its costs finite."""
    scenario = load_scenario("simple-dynamic")
    featurizer = Featurizer(scenario, "rays+control")
    rounds = tuple(Round(eta=MAX_LOG_COST / 7, feature=np.array([0]), threshold=np.array([1e5]),
                         left=np.array([1.0]), right=np.array([1.0]), weight=np.array([1.0]))
                   for _ in range(7))
    assert log_cost_range(rounds)[1] == pytest.approx(MAX_LOG_COST)
    model = Learch.from_costmap(LogCostmap(1, featurizer.dim, rounds), "rays+control")
    world = initial_world(scenario)
    costs = fast_search(world, model.model_, featurizer).costs
    assert np.all(np.isfinite(costs)) and np.all(costs > 1e300)
    assert model.act(world) in valid_commands(world)


# --------------------------------------------------------------------------------------------
# Training stops at the limits, so what it makes loads


@pytest.fixture(scope="module")
def demos():
    from learch.expert.demonstrator import Demonstrator

    scenario = load_scenario("simple-dynamic")
    return [Demonstrator("direct").demonstrate(scenario, seed=s) for s in range(2)]


def test_training_stops_before_the_stump_limit_and_the_model_so_far_loads(demos, tmp_path,
                                                                         monkeypatch):
    monkeypatch.setattr(model_limits, "MAX_TOTAL_STUMPS", 25)
    model = Learch(n_iter=2, n_stumps=10, random_state=0).fit(demos)
    held = sum(len(r.feature) for r in model.rounds_)
    with pytest.raises(ModelLimitReached, match="training stops here"):
        model.partial_fit([], n_iter=5)
    assert sum(len(r.feature) for r in model.rounds_) <= 25 and len(model.history_) >= 2
    assert sum(len(r.feature) for r in model.rounds_) >= held
    loaded = Learch.load(model.save(tmp_path / "m.json"))
    assert loaded.rounds_ == model.rounds_


def test_training_stops_before_costs_could_overflow(demos, monkeypatch):
    monkeypatch.setattr(model_limits, "MAX_LOG_COST", 1.5)
    model = Learch(n_iter=6, step_size=1.0, step_schedule="constant", random_state=0)
    with pytest.raises(ModelLimitReached, match="log-cost S"):
        model.fit(demos)
    assert max(-log_cost_range(model.rounds_)[0], log_cost_range(model.rounds_)[1]) <= 1.5


# --------------------------------------------------------------------------------------------
# Sweep specs quote short values too


@pytest.mark.parametrize("spec, field", [
    ({"train": ["complex"], "test": ["complex"], "demos": 1, "steps": [1], "v" * 100_000: 1},
     "'vvvv"),
    ({"train": ["x" * 100_000], "test": ["complex"], "demos": 1, "steps": [1]}, "train[0]"),
    ({"train": ["complex"], "test": ["complex"], "demos": 1, "steps": [1],
      "options": {"n_iter": "9" * 100_000}}, "options.n_iter"),
    ({"train": ["complex"], "test": ["complex"], "demos": 1, "steps": [1],
      "expert": {"style": "s" * 100_000}}, "expert.style"),
])
def test_a_sweep_spec_error_quotes_a_short_prefix(tmp_path, spec, field):
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, width=10**9))
    with pytest.raises(SpecError) as caught:
        load_spec(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: ") and field in message and "\n" not in message
    assert len(message) <= LONGEST_LINE + len(str(path)), message[:500]
