"""The episodes behind the scene, without a browser: timelines (step back, scrub), plans of
LEARCH policies, watching saved demonstrations, model provenance,
refusals while taken over, what Compare says without models, and the pictures' sizes
(learch_app.episodes, learch_app.provenance, learch_app.frames, learch_app.store)."""

from __future__ import annotations

import io
import json

import pytest

from app_stubs import StubTrainer

from learch_app import text
from learch_app.episodes.compare import CompareEpisode
from learch_app.episodes.correct import CorrectEpisode, CorrectPhase
from learch_app.episodes.demonstrate import DemonstrateEpisode
from learch_app.errors import AppError, RefusedCommand
from learch_app.frames import arrange, compare_picture, correct_picture, fit_cell
from learch_app.policies import PolicyKey, PolicyKind, learch_key
from learch_app.store import AppState
from learch_app.tabs.compare import export
from learch_app.trainer import Trainer, TrainSettings
from learch_app.text import compare_summary
from learch.expert.demonstrator import Demonstrator
from learch.learn import Learch

SCENARIO = "trap"
EXPERT = PolicyKey(PolicyKind.DEMONSTRATOR)


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A small LEARCH model of the bundled scenario (the app's objects share its scenario)."""
    trap = AppState(tmp_path_factory.mktemp("bundled")).scenario(SCENARIO)
    demos = [Demonstrator().demonstrate(trap, start=s, seed=i)
             for i, s in enumerate(trap.starts[:3])]
    return Learch(n_steps=2, n_iter=3).fit(demos)


@pytest.fixture
def state(tmp_path, model):
    return AppState(tmp_path / "data", trainer=StubTrainer({2: model}))


# ------------------------------------------------------------------------------ Compare


def test_compare_steps_back_and_forward_over_the_ticks_played(state):
    compare = CompareEpisode(state, SCENARIO, left=EXPERT, right=learch_key(2))
    for _ in range(3):
        compare.step()
    worlds = [list(side.worlds) for side in compare.sides]
    compare.back()
    view = compare.view()
    assert view.shown_index == 2 and [s.worlds[-1] for s in view.shown] == \
        [w[2] for w in worlds]
    assert "stepped back" in text.compare_summary(view)
    compare.step()  # the recorded tick 3, not a new one
    assert compare.view().cursor is None
    assert [len(s.worlds) for s in compare.sides] == [4, 4]
    compare.step()  # now a new tick
    assert [len(s.worlds) for s in compare.sides] == [5, 5]
    compare.seek(0)
    assert [s.worlds[-1] for s in compare.view().shown] == [w[0] for w in worlds]
    with pytest.raises(RefusedCommand, match="tick 0"):
        compare.back()
    compare.seek(99)
    assert compare.view().cursor is None and compare.view().shown_index == 4


def test_compare_keeps_the_plan_of_every_tick_for_learch_only(state):
    compare = CompareEpisode(state, SCENARIO, left=EXPERT, right=learch_key(2))
    for _ in range(4):
        compare.step()
    expert, learch = compare.view().sides
    assert all(p is None for p in expert.plans)
    assert len(learch.plans) == len(learch.worlds) == 5
    for k, plan in enumerate(learch.plans[:-1]):
        assert plan.world is learch.worlds[k] and len(plan.commands) == 2
        assert set(plan.costs) <= {"up", "left", "stop", "right", "down"}
        assert plan.chosen == min(plan.costs, key=plan.costs.get)
    picture = compare_picture(compare.view())
    assert picture.index == 4 and picture.tracks[1].plans == learch.plans


def test_export_has_one_frame_per_tick_played(state):
    import imageio.v3 as iio

    compare = CompareEpisode(state, SCENARIO, left=EXPERT, right=learch_key(2))
    for _ in range(6):
        compare.step()
    compare.back()  # the export writes every tick played, whatever is shown
    name, data, frames = export(compare.view(), ".gif")
    assert frames == 7 and name.endswith(".gif") and SCENARIO in name
    assert iio.imread(io.BytesIO(data), index=None, extension=".gif").shape[0] == 7


def test_compare_says_what_is_missing_without_models(tmp_path):
    state = AppState(tmp_path / "data")  # no trainer: no model
    compare = CompareEpisode(state, SCENARIO)
    summary = compare_summary(compare.view())
    assert "End of episode" not in summary
    assert "No model yet" in summary and "Demonstrate" in summary
    assert f"learch-nav demo --scenario {SCENARIO} --expert" in summary


def test_sides_say_which_model_version_plays(state, model):
    path = state.models_dir / SCENARIO / "learch-n2.json"
    path.parent.mkdir(parents=True)
    model.save(path)
    compare = CompareEpisode(state, SCENARIO, left=EXPERT, right=learch_key(2))
    expert, learch = compare.view().sides
    assert learch.provenance.iterations == len(model.history_) == 3
    assert learch.provenance.demonstrations == 3
    assert learch.provenance.trained == pytest.approx(path.stat().st_mtime)
    lines = text.compare_models(compare.view())
    assert "LEARCH N=2: 3 iterations on 3 demonstration(s) trained 2" in lines
    assert "Demonstrator: scripted, no training" in lines


# ------------------------------------------------------------------------------ Correct


def test_correct_steps_back_and_takes_over_there(state):
    correct = CorrectEpisode(state, SCENARIO, key=learch_key(2))
    for _ in range(4):
        correct.step()
    assert correct.view().plan is not None
    first = list(correct.worlds)
    correct.back()
    correct.back()
    view = correct.view()
    assert view.shown == first[2] and correct_picture(view).index == 2
    assert view.plan.world is first[2]
    correct.take_over()  # at tick 2: the ticks after it are dropped
    assert correct.takeover == 2 and correct.worlds == first[:3]
    assert correct.view().plan is None
    with pytest.raises(RefusedCommand, match="hand back"):
        correct.back()


def test_changing_model_or_scenario_while_taken_over_is_refused(tmp_path, model):
    state = AppState(tmp_path / "data", trainer=StubTrainer({2: model, 3: model}))
    correct = CorrectEpisode(state, SCENARIO, key=learch_key(2))
    correct.step()
    correct.take_over()
    correct.command("stop")
    before = list(correct.worlds)
    for change in (lambda: correct.set_model(learch_key(3)),
                   lambda: correct.set_scenario("complex"),
                   lambda: correct.set_start_mode(correct.start_mode)):
        with pytest.raises(RefusedCommand, match="hand back"):
            change()
    assert correct.phase is CorrectPhase.TAKEN_OVER and correct.key == learch_key(2)
    assert correct.worlds == before
    correct.hand_back()
    assert correct.phase is CorrectPhase.RETRAINING
    with pytest.raises(RefusedCommand, match="retraining"):
        correct.set_model(learch_key(3))
    correct.poll()
    correct.set_model(learch_key(3))  # once retrained, the model may change
    assert correct.key == learch_key(3)


# ------------------------------------------------------------------------------ Demonstrate


def test_watching_a_saved_demonstration_on_a_timeline(state):
    demo = Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0)
    entry = state.save(demo)
    episode = DemonstrateEpisode(state, SCENARIO)
    episode.command("down")
    episode.watch(entry.name)
    view = episode.view()
    assert view.watching.worlds == tuple(demo.worlds()) and view.watching.shown_index == 0
    with pytest.raises(RefusedCommand, match="Back to recording"):
        episode.command("down")
    episode.forward()
    episode.forward()
    episode.back()
    assert episode.view().watching.shown_index == 1
    episode.seek(len(demo.commands))
    with pytest.raises(RefusedCommand, match="last tick"):
        episode.forward()
    episode.stop_watching()
    assert episode.view().watching is None and episode.commands == ["down"]
    with pytest.raises(AppError, match="no saved demonstration"):
        episode.watch("nothing.yaml")


# ------------------------------------------------------------------------------ store, frames


def test_models_of_every_n_on_disk_are_offered_after_a_restart(tmp_path, model):
    """Regression: models of N=2 and N=3 vanished after a restart (only the N of the
    settings were loaded)."""
    data = tmp_path / "data"
    state = AppState(data)
    state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0))
    folder = data / "models" / SCENARIO
    folder.mkdir(parents=True)
    model.save(folder / "learch-n2.json")
    trainer = Trainer(data / "models", TrainSettings(steps=(1, 5)))
    restarted = AppState(data, trainer=trainer)
    restarted.resume()
    assert trainer.steps() == (1, 2, 5)
    assert learch_key(2) in restarted.policy_keys()
    assert isinstance(restarted.policy(SCENARIO, learch_key(2)), Learch)


def test_pictures_fill_the_canvas():
    from learch.core.scenario import load_scenario
    from learch.core.world import initial_world
    from learch.render.movie import Track
    from learch_app.frames import MARGIN, TOAST_ROOM, Picture, grid_size, picture_sizes

    scenario = load_scenario("complex")
    world = initial_world(scenario)
    picture = Picture(tuple(Track(f"LEARCH N={n}", (world,), (None,), "") for n in (1, 2)), 0)
    titles = [t.label for t in picture.tracks]
    for width, height in ((1500, 1040), (860, 780)):
        cell, columns = arrange(picture, width, height)
        assert cell == max(fit_cell(scenario, titles, width, height, c) for c in (1, 2))
        w, h = grid_size(picture_sizes(scenario, titles, cell), columns)
        room_w, room_h = width - 2 * MARGIN, height - MARGIN - TOAST_ROOM
        assert w <= room_w and h <= room_h
        bigger = grid_size(picture_sizes(scenario, titles, cell + 1), columns)
        assert bigger[0] > room_w or bigger[1] > room_h
    assert arrange(picture, 1500, 1040)[1] == 2  # wide: side by side
    assert arrange(picture, 700, 1040)[1] == 1  # tall and narrow: one above the other