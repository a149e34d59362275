"""Drafts per browser tab, without a browser (learch_app.drafts, the Demonstrate episode; issue 18
item 1): a reloaded tab is offered its drafts, a new recording never overwrites one, other
tabs never see them, Scenario and Start changes keep the recording as a draft."""

from __future__ import annotations

import json

import pytest

from learch_app import drafts
from learch_app.drafts import DraftStore
from learch_app.episodes.common import StartMode
from learch_app.episodes.demonstrate import DemonstrateEpisode
from learch_app.errors import RefusedCommand
from learch_app.session import Session
from learch_app.store import AppState

SCENARIO = "trap"
TAB_A, TAB_B = "a" * 32, "b" * 32


@pytest.fixture
def state(tmp_path):
    return AppState(tmp_path / "data")


def record(episode, commands):
    for command in commands:
        episode.command(command)


def on_disk(state, tab):
    return [json.loads(p.read_text())["commands"] for p in DraftStore(state.data_dir, tab).paths()]


def reload(state, episode, tab, scenario=SCENARIO):
    """What a reload does: the old view goes, a new episode of the same tab comes."""
    episode.close()
    return DemonstrateEpisode(state, scenario, seed=7, tab=tab)


def test_a_reloaded_tab_resumes_its_draft(state):
    first = DemonstrateEpisode(state, SCENARIO, seed=1, tab=TAB_A)
    record(first, ("down", "down", "stop"))
    assert on_disk(state, TAB_A) == [["down", "down", "stop"]]
    second = reload(state, first, TAB_A, scenario="complex")
    assert second.view().draft.commands == ("down", "down", "stop")
    assert second.resume_draft() == 3
    view = second.view()
    assert view.draft is None and view.scenario.name == SCENARIO
    assert view.commands == ("down", "down", "stop") and view.start == first.start
    assert view.worlds == tuple(first.worlds)
    second.command("stop")  # records on into the same file
    assert on_disk(state, TAB_A) == [["down", "down", "stop", "stop"]]


def test_a_key_after_reload_does_not_overwrite_the_draft(state):
    """The issue's defect: 20 commands, reload, one key: the 20 were replaced by 1."""
    first = DemonstrateEpisode(state, SCENARIO, seed=1, tab=TAB_A)
    record(first, ["stop"] * 20)
    second = reload(state, first, TAB_A)
    second.command("down")
    assert sorted(map(len, on_disk(state, TAB_A))) == [1, 20]
    view = second.view()
    assert view.draft is not None and len(view.draft.commands) == 20  # still offered
    assert second.resume_draft() == 20  # the 1-command recording is kept as a draft
    assert sorted(map(len, on_disk(state, TAB_A))) == [1, 20]
    assert len(second.view().draft.commands) == 1


def test_another_tab_never_sees_nor_touches_the_drafts(state):
    a = DemonstrateEpisode(state, SCENARIO, seed=1, tab=TAB_A)
    record(a, ("down", "stop"))
    b = DemonstrateEpisode(state, SCENARIO, seed=2, tab=TAB_B)
    assert b.view().draft is None
    with pytest.raises(RefusedCommand, match="no draft"):
        b.drop_draft()
    record(b, ("stop",))
    b.discard()
    assert on_disk(state, TAB_A) == [["down", "stop"]] and on_disk(state, TAB_B) == []
    a.command("down")
    assert on_disk(state, TAB_A) == [["down", "stop", "down"]]


def test_a_live_recording_is_not_offered_to_a_duplicate_of_its_tab(state):
    """Two views of one tab id (a browser's Duplicate tab): the draft being recorded is
    claimed; the other view is not offered it, so they never write one file."""
    a = DemonstrateEpisode(state, SCENARIO, seed=1, tab=TAB_A)
    record(a, ("down",))
    twin = DemonstrateEpisode(state, SCENARIO, seed=2, tab=TAB_A)
    assert twin.view().draft is None
    a.close()
    twin.refresh_drafts()
    assert twin.view().draft.commands == ("down",)


def test_drop_draft_deletes_only_the_one_asked_about(state):
    first = DemonstrateEpisode(state, SCENARIO, seed=1, tab=TAB_A)
    record(first, ("down",))
    first.restart(keep=True)
    record(first, ("stop", "stop"))
    second = reload(state, first, TAB_A)
    offered = second.view().draft
    assert second.view().drafts_waiting == 2
    older = second.offers[1][1]
    with pytest.raises(RefusedCommand, match="changed"):
        second.drop_draft(older)  # not the newest one: nothing dropped
    assert len(on_disk(state, TAB_A)) == 2
    assert second.drop_draft(offered) == offered
    assert on_disk(state, TAB_A) == [list(older.commands)]


@pytest.mark.parametrize("change", ["scenario", "start"])
def test_a_scenario_or_start_change_keeps_the_recording_as_a_draft(state, change):
    episode = DemonstrateEpisode(state, SCENARIO, seed=1, tab=TAB_A)
    record(episode, ["stop"] * 10)
    if change == "scenario":
        episode.set_scenario("complex")
    else:
        episode.set_start_mode(StartMode.RANDOM)
    view = episode.view()
    assert view.commands == () and view.draft.commands == ("stop",) * 10
    assert episode.resume_draft() == 10
    assert episode.view().scenario.name == SCENARIO


@pytest.mark.parametrize("end", ["finish", "discard", "undo"])
def test_the_draft_goes_when_the_recording_does(state, end):
    episode = DemonstrateEpisode(state, SCENARIO, tab=TAB_A)
    episode.command("down")
    assert len(on_disk(state, TAB_A)) == 1
    getattr(episode, end)()
    assert on_disk(state, TAB_A) == []
    assert reload(state, episode, TAB_A).view().draft is None


def test_a_broken_draft_is_not_offered_and_kept(state, caplog):
    store = DraftStore(state.data_dir, TAB_A)
    path = store.new_path()
    path.parent.mkdir(parents=True)
    path.write_text('{"scenario": "trap", "start": [3], "seed": 1, "commands": ["up"]}')
    assert DemonstrateEpisode(state, SCENARIO, tab=TAB_A).view().draft is None
    assert "start: expected [x, y]" in caplog.text and path.exists()


def test_a_tab_id_is_hexadecimal_digits(state):
    with pytest.raises(ValueError, match="tab id"):
        DraftStore(state.data_dir, "../escape")
    assert drafts.TAB.fullmatch(Session(state, SCENARIO).tab)


def test_a_session_without_a_tab_gets_its_own(state):
    a, b = Session(state, SCENARIO), Session(state, SCENARIO)
    a.demonstrate.command("down")
    assert a.tab != b.tab and b.demonstrate.view().draft is None


# ------------------------------------------------------------------------------ Start


def test_start_offers_the_scenarios_listed_starts(state):
    from learch_app.tabs.demonstrate import DemonstrateTab

    episode = DemonstrateEpisode(state, SCENARIO, seed=1, tab=TAB_A)
    starts = episode.scenario.starts
    options = DemonstrateTab._start_options(episode.view())
    assert options[:2] == ["default", "random"] and len(options) == 1 + len(starts)
    assert options[2] == f"start 2 ({starts[1][0]}, {starts[1][1]})"
    episode.set_listed_start(2)
    view = episode.view()
    assert view.start == starts[2] and view.worlds[0].robot == starts[2]
    assert DemonstrateTab._start_value(view) == options[3]
    episode.command("stop")
    entry = episode.finish()
    assert entry.demo.start == starts[2]
    assert episode.view().start == starts[2]  # the next recording starts there too
    with pytest.raises(RefusedCommand, match="lists"):
        episode.set_listed_start(len(starts))
    episode.set_scenario("complex")
    assert episode.view().listed_start is None
    assert episode.view().start == episode.scenario.starts[0]


def test_a_draft_from_a_listed_start_resumes_there(state):
    first = DemonstrateEpisode(state, SCENARIO, seed=1, tab=TAB_A)
    first.set_listed_start(3)
    first.command("stop")
    second = reload(state, first, TAB_A)
    second.resume_draft()
    view = second.view()
    assert view.start == view.scenario.starts[3] and view.listed_start == 3
