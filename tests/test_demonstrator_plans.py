"""The demonstrator's plans pinned (docs/design.md §4): its output on every bundled scenario, generated
open worlds and family worlds is the recorded fixture's (demonstrator_plans.json).
``python tests/test_demonstrator_plans.py --record`` rewrites it."""

from __future__ import annotations

import hashlib
import json
import zlib
from pathlib import Path

import numpy as np
import pytest

from learch.expert.demonstrator import STYLES, Demonstrator, DemonstratorError
from learch.core.scenario import parse_scenario
from learch.core.world import initial_world, step, valid_commands

from demonstrator_cases import SCENARIOS, demonstrator


# --------------------------------------------------------------------------------------------
# Plans pinned: the demonstrator's output on every bundled scenario, generated open worlds and
# three family worlds, recorded before the planner was rewritten for big worlds.
# ``python tests/test_demonstrator_plans.py --record`` rewrites the fixture (only do that for an
# intended change of the demonstrator's behaviour).

PLANS_FIXTURE = Path(__file__).with_name("demonstrator_plans.json")
PINNED_NOISE_SEEDS = (0, 1, 2)
PINNED_WALKS = 2
BIG_WORLDS = ("open-50-0", "open-100-0")
"""Pinned with fewer cases: the first start, one noise seed, one walk."""


def _digest(value) -> str:
    return hashlib.sha256(json.dumps(value).encode()).hexdigest()[:16]


def _pinned_scenarios(fixture: dict | None = None) -> dict:
    """Bundled scenarios, the generated open 25x25 worlds and the family worlds of the fixture."""
    from learch.repro.scale import load_scale_world

    scenarios = dict(SCENARIOS)
    for seed in range(3):
        scenarios[f"open-25-{seed}"] = load_scale_world(25, seed)
    for name in BIG_WORLDS:
        size, seed = (int(v) for v in name.split("-")[1:])
        scenarios[name] = load_scale_world(size, seed)
    families = (fixture or {}).get("family_worlds") or _family_worlds()
    for name, text in families.items():
        scenarios[name] = parse_scenario(text, source=name)
    return scenarios


def _family_worlds() -> dict[str, str]:
    from learch.repro.families import FAMILIES, generate

    return {f"{family}-0": generate(family, 0, check=False) for family in FAMILIES}


def _demonstration_outcome(expert: Demonstrator, scenario, start, seed: int):
    try:
        demo = expert.demonstrate(scenario, start=start, seed=seed, created="x")
    except DemonstratorError:
        return "no plan"
    return "".join(c[0] for c in demo.commands)


def _walk_outcome(expert: Demonstrator, scenario, walk: int, salt: int) -> list:
    """``plan()`` and ``act()`` along a random walk (random valid commands) from a start."""
    rng = np.random.default_rng([walk, salt])
    world = initial_world(scenario, scenario.starts[walk % len(scenario.starts)])
    stride = max(1, scenario.horizon // 30)
    last_move = None
    outcome = []
    while not world.over:
        if world.tick % stride == 0:
            plan = expert.plan(world, last_move)
            outcome.append(None if plan is None
                           else ["".join(c[0] for c in plan.commands), plan.collisions, plan.cost])
            outcome.append(expert.act(world))
        valid = valid_commands(world)
        command = valid[int(rng.integers(len(valid)))]
        if command != "stop":
            last_move = command
        world = step(world, command)
    return outcome


def pinned_cases(scenarios: dict):
    """``(key, outcome thunk)`` for every pinned case, in a fixed order."""
    for name in sorted(scenarios):
        scenario, salt = scenarios[name], zlib.crc32(name.encode())
        big = name in BIG_WORLDS
        for style in STYLES:
            expert = Demonstrator(style)
            for start in scenario.starts[:1] if big else scenario.starts:
                yield (f"{name}|{style}|0|{list(start)}",
                       lambda e=expert, s=start: _demonstration_outcome(e, scenario, s, 0))
                for seed in PINNED_NOISE_SEEDS[:1] if big else PINNED_NOISE_SEEDS:
                    noisy = expert.with_noise(0.3)
                    yield (f"{name}|{style}|0.3|{list(start)}|{seed}",
                           lambda e=noisy, s=start, r=seed: _demonstration_outcome(e, scenario, s, r))
            walker = Demonstrator(style)
            walker._tables = expert._tables
            for walk in range(1 if big else PINNED_WALKS):
                yield (f"{name}|{style}|walk{walk}",
                       lambda e=walker, w=walk, k=salt: _walk_outcome(e, scenario, w, k))


@pytest.fixture(scope="module")
def pinned():
    fixture = json.loads(PLANS_FIXTURE.read_text())
    return fixture, _pinned_scenarios(fixture)


@pytest.mark.parametrize("name", sorted(json.loads(PLANS_FIXTURE.read_text())["scenario_hashes"]))
def test_plans_are_the_pinned_ones(pinned, name):
    """Demonstrations (styles, noise 0 and 0.3, seeds) and plan()/act() along random walks are
    exactly those recorded before the planner was rewritten for big worlds."""
    fixture, scenarios = pinned
    assert scenarios[name].content_hash == fixture["scenario_hashes"][name], (
        f"{name}: the world is not the pinned one")
    cases = [(key, thunk) for key, thunk in pinned_cases({name: scenarios[name]})]
    assert len(cases) == sum(key.startswith(f"{name}|") for key in fixture["cases"])
    wrong = [key for key, thunk in cases if _digest(thunk()) != fixture["cases"][key]]
    assert not wrong, f"{len(wrong)} of {len(cases)} cases differ, e.g. {wrong[:5]}"



WINDOWED_WORLDS = ["complex", "trap", "smooth-turn", "gateway-cut-in", "open-25-0", "random-0"]


@pytest.mark.parametrize("name", WINDOWED_WORLDS)
def test_windowed_tables_give_the_pinned_plans(pinned, name, monkeypatch):
    """The tables big worlds fall back on (from the world asked about, over a short window)
    give the same demonstrations and plans as the whole table on small worlds. The forward
    search big worlds try first is given no states (it stops at once, and the windowed table
    answers every question); tests/test_forward_search.py checks the forward search itself."""
    import learch.expert.demonstrator as demonstrator_module
    import learch.expert.tables as tables_module

    monkeypatch.setattr(tables_module, "FULL_TABLE_STATES", 0)
    monkeypatch.setattr(demonstrator_module, "SEARCH_LIMIT", 1)
    fixture, scenarios = pinned
    wrong = [key for key, thunk in pinned_cases({name: scenarios[name]})
             if _digest(thunk()) != fixture["cases"][key]]
    assert not wrong, f"{len(wrong)} cases differ, e.g. {wrong[:5]}"


def record_fixture() -> None:
    families = _family_worlds()
    scenarios = _pinned_scenarios({"family_worlds": families})
    cases = {key: _digest(thunk()) for key, thunk in pinned_cases(scenarios)}
    hashes = {name: scenarios[name].content_hash for name in sorted(scenarios)}
    PLANS_FIXTURE.write_text(json.dumps(
        {"scenario_hashes": hashes, "family_worlds": families, "cases": cases}, indent=0) + "\n")
    print(f"{len(cases)} cases written to {PLANS_FIXTURE}")


if __name__ == "__main__":
    import sys

    if sys.argv[1:] == ["--record"]:
        record_fixture()
