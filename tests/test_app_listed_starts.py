"""Start in Compare and Correct offers the scenario's listed starts, as Demonstrate does
(issue 18 item 6; learch_app.episodes.common.Paced, learch_app.tabs.base.start_options). No
learner, no browser."""

from __future__ import annotations

import pytest

from learch_app.episodes.common import StartMode
from learch_app.episodes.compare import CompareEpisode
from learch_app.episodes.correct import CorrectEpisode
from learch_app.errors import RefusedCommand
from learch_app.policies import PolicyKey, PolicyKind
from learch_app.store import AppState
from learch_app.tabs.base import start_options, start_value

SCENARIO = "complex"  # lists several starts


@pytest.fixture
def state(tmp_path):
    return AppState(tmp_path / "data")


@pytest.mark.parametrize("make", [
    lambda state: CompareEpisode(state, SCENARIO, seed=1,
                                 left=PolicyKey(PolicyKind.DEMONSTRATOR),
                                 right=PolicyKey(PolicyKind.DEMONSTRATOR)),
    lambda state: CorrectEpisode(state, SCENARIO, seed=1),
], ids=["compare", "correct"])
def test_a_listed_start_is_offered_chosen_and_kept(state, make):
    episode = make(state)
    starts = episode.scenario.starts
    assert len(starts) >= 3
    options = start_options(episode.view())
    assert options[:2] == ["default", "random"] and len(options) == 1 + len(starts)
    episode.set_listed_start(2)
    view = episode.view()
    assert view.listed_start == 2 and start_value(view) == options[3]
    worlds = view.sides[0].worlds if hasattr(view, "sides") else view.worlds
    assert worlds[0].robot == starts[2]
    episode.reset()  # a reset keeps the start chosen
    assert episode.start == starts[2]
    with pytest.raises(RefusedCommand, match="lists"):
        episode.set_listed_start(len(starts))
    episode.set_start_mode(StartMode.DEFAULT)
    assert episode.view().listed_start is None and episode.start == starts[0]
    assert start_value(episode.view()) == "default"
    episode.set_listed_start(1)
    episode.set_scenario("simple-dynamic")  # another scenario: its own default start
    assert episode.view().listed_start is None
    assert episode.start == episode.scenario.starts[0]
