"""Sessions, episodes and shared data without a browser: Demonstrate, the saved demonstrations, the
live figures (learch_app.session, learch_app.episodes, learch_app.store)."""

from __future__ import annotations

import threading

import pytest

from learch_app.episodes.common import StartMode, figures
from learch_app.episodes.demonstrate import DemonstrateEpisode, DemoPhase
from learch_app.errors import RefusedCommand, UploadError
from learch_app.policies import PolicyKey, PolicyKind, learch_key
from learch_app.session import Session
from learch_app.store import AppState
from learch.demos import files as demos_io
from learch.expert.demonstrator import Demonstrator
from learch.core.world import initial_world


from app_fakes import SCENARIO, expert_commands, state


# ------------------------------------------------------------------------------ Demonstrate


def test_command_advances_one_tick(state):
    episode = DemonstrateEpisode(state, SCENARIO)
    world = episode.command("up")
    assert world.tick == 1 and episode.commands == ["up"]
    assert world.robot == (episode.start[0], episode.start[1] + 1)


def test_invalid_command_is_refused_and_changes_nothing(state):
    episode = DemonstrateEpisode(state, SCENARIO)  # default start (1, 0)
    episode.command("left")  # now at the left border
    before = (list(episode.worlds), list(episode.commands))
    with pytest.raises(RefusedCommand, match="off the map"):
        episode.command("left")
    with pytest.raises(RefusedCommand, match="not a command of scenario"):
        episode.command("down")  # the 3x8 world has no 'down'
    assert (episode.worlds, episode.commands) == before


def test_undo_goes_one_tick_back(state):
    episode = DemonstrateEpisode(state, SCENARIO)
    episode.command("up")
    episode.command("right")
    assert episode.undo().tick == 1
    assert episode.commands == ["up"]
    episode.undo()
    with pytest.raises(RefusedCommand, match="nothing to undo"):
        episode.undo()


def test_finish_saves_a_human_demonstration(state):
    episode = DemonstrateEpisode(state, SCENARIO)
    for command in ("up", "up", "right"):
        episode.command(command)
    entry = episode.finish()
    path = state.demos_dir / entry.name
    loaded = demos_io.load_demonstration(path)
    assert loaded.commands == ("up", "up", "right")
    assert loaded.source == "human" and loaded.start == (1, 0)
    assert episode.commands == [] and episode.world.tick == 0  # a new episode begins
    assert state.counts() == {(SCENARIO, "human"): 1}


def test_finish_with_nothing_is_refused(state):
    with pytest.raises(RefusedCommand):
        DemonstrateEpisode(state, SCENARIO).finish()
    assert not list(state.demos_dir.iterdir())


def test_discard_saves_nothing(state):
    episode = DemonstrateEpisode(state, SCENARIO)
    episode.command("up")
    episode.discard()
    assert episode.commands == [] and not list(state.demos_dir.iterdir())


def test_episode_ends_at_last_waypoint_then_asks(state):
    episode = DemonstrateEpisode(state, SCENARIO)
    for command in expert_commands(state):
        episode.command(command)
    assert episode.world.done and episode.phase is DemoPhase.ENDED
    with pytest.raises(RefusedCommand, match="Finish"):
        episode.command("stop")
    episode.undo()
    assert episode.phase is DemoPhase.RECORDING
    episode.command(expert_commands(state)[-1])
    episode.finish()
    assert len(state.entries(SCENARIO)) == 1


def test_episode_ends_at_horizon(state):
    episode = DemonstrateEpisode(state, SCENARIO)
    horizon = episode.scenario.horizon
    for _ in range(horizon):
        episode.command("stop")
    assert episode.world.timed_out and episode.phase is DemoPhase.ENDED


def test_random_start_is_a_valid_start(state):
    episode = DemonstrateEpisode(state, SCENARIO, seed=3)
    episode.set_start_mode(StartMode.RANDOM)
    starts = {episode.start}
    for _ in range(10):
        episode.restart()
        starts.add(episode.start)
    assert starts <= set(episode.scenario.starts) and len(starts) > 1


def test_scenario_switch_restarts(state):
    episode = DemonstrateEpisode(state, SCENARIO)
    episode.command("up")
    episode.set_scenario("complex")
    assert episode.scenario.name == "complex" and episode.commands == []


# ------------------------------------------------------------------------------ shared data


def test_counts_delete_and_read(state):
    scenario = state.scenario(SCENARIO)
    expert = state.save(Demonstrator().demonstrate(scenario, seed=0))
    episode = DemonstrateEpisode(state, SCENARIO)
    episode.command("up")
    human = episode.finish()
    assert state.counts() == {(SCENARIO, "expert"): 1, (SCENARIO, "human"): 1}
    assert state.read(expert.name) == (state.demos_dir / expert.name).read_bytes()
    version = state.version
    state.delete(human.name)
    assert state.version > version
    assert not (state.demos_dir / human.name).exists()
    assert state.counts() == {(SCENARIO, "expert"): 1}


def test_saved_data_survives_a_restart(state):
    state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=1))
    again = AppState(state.data_dir)
    assert [e.name for e in again.entries()] == [e.name for e in state.entries()]


def test_upload_round_trip(state, tmp_path):
    entry = state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=2))
    data = state.read(entry.name)
    other = AppState(tmp_path / "other")
    uploaded = other.upload(entry.name, data)
    assert uploaded.demo.commands == entry.demo.commands
    assert other.counts() == {(SCENARIO, "expert"): 1}


@pytest.mark.parametrize("content", [b"\x00\x01 not yaml {{{", b"", b"commands: [up]\n",
                                     b"- a list\n"])
def test_bad_upload_is_refused_and_changes_nothing(state, content):
    version = state.version
    with pytest.raises(UploadError, match="mine.yaml"):
        state.upload("mine.yaml", content)
    assert state.version == version
    assert not list(state.demos_dir.iterdir())


def test_truncated_upload_is_refused(state):
    entry = state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=2))
    data = state.read(entry.name)
    with pytest.raises(UploadError):
        state.upload("cut.yaml", data[: len(data) // 2])
    assert len(state.entries()) == 1


def test_two_sessions_saving_at_once_lose_nothing(state):
    sessions = [Session(state, SCENARIO, seed=i) for i in range(2)]
    errors = []

    def work(session):
        try:
            for _ in range(5):
                session.demonstrate.command("up")
                session.demonstrate.finish()
        except Exception as error:  # pragma: no cover - the assertion reports it
            errors.append(error)

    threads = [threading.Thread(target=work, args=(s,)) for s in sessions]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert len(state.entries()) == 10
    assert len(list(state.demos_dir.iterdir())) == 10


# ------------------------------------------------------------------------------ figures


def test_figures_of_an_expert_episode(state):
    scenario = state.scenario(SCENARIO)
    demo = Demonstrator().demonstrate(scenario, seed=0)
    worlds = demo.worlds()
    fig = figures(worlds)
    assert fig.done and fig.waypoints == fig.n_waypoints == len(scenario.waypoints)
    assert fig.tick == len(demo.commands)
    stuck = figures(_stops(scenario, 12)[0])
    assert stuck.stuck and stuck.longest_stall == 12 and not stuck.done


def _stops(scenario, k):
    from learch.core.world import rollout

    commands = ["stop"] * k
    return rollout(initial_world(scenario), commands), commands


def test_policy_key_labels_round_trip():
    for key in (learch_key(1), learch_key(5), PolicyKey(PolicyKind.BASELINE),
                PolicyKey(PolicyKind.DEMONSTRATOR)):
        assert PolicyKey.parse(key.label) == key


