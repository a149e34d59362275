"""What the demonstrator's tests share: the bundled scenarios, one demonstrator per style (its
tables built once), the checks of one episode."""

from __future__ import annotations



from learch.expert.demonstrator import Demonstrator
from learch.core.scenario import bundled_names, load_scenario
from learch.core.world import valid_commands

SCENARIOS = {name: load_scenario(name) for name in bundled_names()}
_DEMONSTRATORS: dict[str, Demonstrator] = {}


def demonstrator(style: str, noise: float = 0.0) -> Demonstrator:
    """One demonstrator per style for the whole module, so its tables are built once."""
    if style not in _DEMONSTRATORS:
        _DEMONSTRATORS[style] = Demonstrator(style)
    base = _DEMONSTRATORS[style]
    return base if noise == 0 else base.with_noise(noise)


def direction_changes(commands) -> int:
    moves = [c for c in commands if c != "stop"]
    return sum(a != b for a, b in zip(moves, moves[1:]))


def check_episode(demo, scenario):
    worlds = demo.worlds()
    final = worlds[-1]
    assert final.done, f"{scenario.name}: did not reach every waypoint"
    assert len(demo.commands) <= scenario.horizon
    assert not any(w.done for w in worlds[:-1]), "commands continue after the last waypoint"
    for before, command in zip(worlds, demo.commands):
        assert command in valid_commands(before)
    return final

