"""The same set of demonstrations gives the same model, bit for bit, whatever their order
(learch.learn.ordering): through fit, partial_fit, the baseline and ``learch-nav train``."""

from __future__ import annotations

import random

import pytest

from learch.cli import main
from learch.core.scenario import load_scenario
from learch.demos.files import save_demonstration
from learch.expert.demonstrator import Demonstrator
from learch.learn.baseline import BehaviourCloning
from learch.learn.learner import Learch
from learch.learn.ordering import canonical_order, content_key


@pytest.fixture(scope="module")
def demos():
    scenario = load_scenario("complex")
    made = [Demonstrator(noise=0.2).demonstrate(scenario, seed=seed) for seed in range(4)]
    simple = load_scenario("simple-dynamic")
    return made + [Demonstrator(noise=0.2).demonstrate(simple, seed=seed) for seed in range(2)]


def shuffled(items, seed):
    items = list(items)
    random.Random(seed).shuffle(items)
    return items


def test_the_canonical_order_is_by_content_not_by_creation(demos):
    import dataclasses

    renamed = [dataclasses.replace(d, created=f"2030-01-0{i + 1}T00:00:00+00:00")
               for i, d in enumerate(demos)]
    assert [content_key(d) for d in canonical_order(shuffled(renamed, 1))] == \
        [content_key(d) for d in canonical_order(demos)]
    assert len({content_key(d) for d in demos}) == len(demos)


@pytest.mark.parametrize("cost", ["indexed", "shared"])
def test_fit_gives_one_model_whatever_the_order(demos, tmp_path, cost):
    complex_demos = demos[:4]
    files = []
    for seed in range(3):
        order = complex_demos if seed == 0 else shuffled(complex_demos, seed)
        model = Learch(n_steps=2, n_iter=3, cost=cost).fit(order)
        files.append(model.save(tmp_path / f"m{seed}.json").read_bytes())
    assert files[0] == files[1] == files[2]


def test_partial_fit_gives_one_model_whatever_the_order_within_each_batch(demos, tmp_path):
    complex_demos = demos[:4]
    files = []
    for seed in range(2):
        model = Learch(n_steps=2, n_iter=2)
        model.partial_fit(shuffled(complex_demos[:2], seed))
        model.partial_fit(shuffled(complex_demos[2:], seed + 7))
        files.append(model.save(tmp_path / f"p{seed}.json").read_bytes())
    assert files[0] == files[1]


def test_the_baseline_is_one_model_whatever_the_order(demos, tmp_path):
    complex_demos = demos[:4]
    a = BehaviourCloning().fit(complex_demos).save(tmp_path / "a.json").read_bytes()
    b = BehaviourCloning().fit(shuffled(complex_demos, 3)).save(tmp_path / "b.json").read_bytes()
    assert a == b


def test_train_writes_identical_files_for_renamed_demonstration_files(demos, tmp_path, capsys):
    complex_demos = demos[:4]
    outputs = []
    for run, names in enumerate((["a", "b", "c", "d"], ["z", "y", "x", "w"])):
        folder = tmp_path / f"demos{run}"
        folder.mkdir()
        for name, demo in zip(names, complex_demos):  # listed a..d, then w..z: reversed
            saved = save_demonstration(demo, folder)
            saved.rename(folder / f"{name}.yaml")
        out = tmp_path / f"out{run}"
        code = main(["train", "--demos", str(folder), "--steps", "1", "2", "--n-iter", "2",
                     "--cost", "shared", "--safety", "off", "--out", str(out), "--baseline"])
        assert code == 0, capsys.readouterr().err
        outputs.append({p.name: p.read_bytes() for p in sorted(out.iterdir())})
    assert sorted(outputs[0]) == ["baseline.json", "learch-N1.json", "learch-N2.json"]
    assert outputs[0] == outputs[1]
    loaded = Learch.load(tmp_path / "out0" / "learch-N2.json")
    assert (loaded.cost, loaded.safety, loaded.train_safety) == ("shared", "off", "off")
