"""The robot asks for help in the page (docs/design.md §8; issue 16, items 3-4), without a browser: in
Correct play pauses at the tick it asks, the robot is ringed and the panel says why; Take over
there records ``asked:<reason>``, Go on declines (counted); after a retrain the page says
whether the fix held; Compare counts each policy's requests.

The model is a real LEARCH model (N=1, as trained, no shield) from two expert demonstrations of
``simple-dynamic``: it plans into an agent at tick 2 though waiting is safe, so it asks
``predicted-collision`` there (a reason with no threshold)."""

from __future__ import annotations

import pytest

from learch_app.episodes.common import Play
from learch_app.episodes.compare import CompareEpisode
from learch_app.episodes.correct import CorrectEpisode, CorrectPhase
from learch_app.frames import correct_picture, render_marks
from learch_app.policies import SHIELD, learch_key
from learch_app.store import AppState
from learch_app.text import compare_summary, correct_message
from app_stubs import PROBE_SCENARIO, StubTrainer, probe_model
from learch.demos import files as demos_io
from learch.learn.learner import Learch

SCENARIO = PROBE_SCENARIO


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    _, plain = probe_model(tmp_path_factory.mktemp("probe"))
    careful = Learch.from_costmap(plain.model_, plain.feature_set_, safety=SHIELD)
    return plain, careful


@pytest.fixture
def state(tmp_path, models):
    return AppState(tmp_path / "data", trainer=StubTrainer({1: models[0]}))


def play_until_asked(correct, limit: int = 30):
    correct.toggle_play()
    now = 0.0
    while correct.asking is None and not correct.world.over and now < limit:
        now += 1.0
        correct.advance(now)
    return correct.asking


def test_play_pauses_where_the_robot_asks_and_the_page_says_why(state):
    correct = CorrectEpisode(state, SCENARIO, key=learch_key(1))
    request = play_until_asked(correct)
    assert request is not None and request.reason == "predicted-collision"
    view = correct.view()
    assert view.play is Play.PAUSED and view.world.tick == request.tick and view.asked == 1
    assert request.detail in correct_message(correct.message) and "Take over" in correct_message(correct.message)
    marks = render_marks(correct_picture(view), cell=24)[0]
    assert "help" in dict(marks.sprites)
    correct.back()  # stepped back: the marker is for the tick asked only
    assert "help" not in dict(render_marks(correct_picture(correct.view()), cell=24)[0].sprites)


def test_take_over_where_asked_records_the_reason_and_the_fix_holds(state, models):
    correct = CorrectEpisode(state, SCENARIO, key=learch_key(1))
    request = play_until_asked(correct)
    correct.take_over()
    assert correct.takeover == request.tick and "asked for help here" in correct_message(correct.message)
    assert correct.trouble is not None and correct.trouble.kind == "collision"
    assert correct.trouble.tick >= request.tick
    correct.command("stop")
    entry = correct.hand_back()
    demo = demos_io.load_demonstration(state.demos_dir / entry.name)
    assert demo.takeover_reason == "asked:predicted-collision"
    assert (demo.instances_from, demo.handback, demo.teacher_ticks) == (request.tick,
                                                                        request.tick + 1, 1)
    state.trainer.models[1] = models[1]  # the retrained model: it no longer walks into it
    assert correct.poll()
    fix = correct.view().fix
    assert fix.held is True and fix.recurred is None and fix.seconds >= 0
    status = correct.view()
    from learch_app import text
    line = text.correct_status(status)
    assert "The fix held" in line and f"collision at tick {correct.trouble.tick} is gone" in line
    assert "Retrained in" in line


def test_the_page_says_when_the_fix_did_not_hold(state):
    correct = CorrectEpisode(state, SCENARIO, key=learch_key(1))
    play_until_asked(correct)
    correct.take_over()
    correct.command("stop")
    correct.hand_back()
    assert correct.poll()  # the same model again: the collision comes back
    fix = correct.view().fix
    assert fix.held is False and fix.recurred.kind == "collision"
    from learch_app import text
    assert "did not hold" in text.correct_status(correct.view())


def test_go_on_declines_is_counted_and_a_later_take_over_is_chosen(state):
    correct = CorrectEpisode(state, SCENARIO, key=learch_key(1))
    request = play_until_asked(correct)
    correct.go_on()
    view = correct.view()
    assert view.asking is None and view.declined == 1 and view.world.tick == request.tick + 1
    correct.take_over()
    correct.command("stop")
    entry = correct.hand_back()
    assert demos_io.load_demonstration(state.demos_dir / entry.name).takeover_reason == "chosen"


def test_compare_counts_how_often_each_policy_asked(tmp_path, models):
    state = AppState(tmp_path / "data", trainer=StubTrainer({1: models[0]}))
    compare = CompareEpisode(state, SCENARIO, left=learch_key(1), right=learch_key(1, SHIELD))
    while not compare.over:
        compare.step()
    plain, shielded = compare.view().sides
    assert [r.reason for r in plain.asks][:1] == ["predicted-collision"]
    assert "predicted-collision" not in [r.reason for r in shielded.asks]
    summary = compare_summary(compare.view())
    row = next(line for line in summary.splitlines() if line.startswith("| asked for help"))
    assert f"| {len(plain.asks)} (predicted-collision" in row


def test_the_train_tab_counts_teacher_ticks_and_draws_the_curve_against_them():
    import types

    import numpy as np

    from learch_app.tabs.train import joined_ticks, teacher_curve

    demo = lambda ticks: types.SimpleNamespace(teacher_ticks=ticks, n=ticks)  # noqa: E731
    entries = [types.SimpleNamespace(demo=demo(t)) for t in (10, 4, 6)]
    weight = lambda d: 2 if d.n == 4 else 1  # noqa: E731  (a correction counts twice)
    instances = lambda d: d.n  # noqa: E731
    records = [{"n_instances": i, "error_without_loss": e}
               for i, e in ((10, 0.5), (10, 0.4), (18, 0.3), (24, 0.2), (24, None))]
    status = types.SimpleNamespace(n=5, history=records)
    assert joined_ticks(status, entries, weight, instances) == [10, 10, 14, 20, 20]
    other = types.SimpleNamespace(n=1, history=[{"n_instances": 18, "error_without_loss": 0.9}])
    x, five, one = teacher_curve([status, other],
                                 lambda s: joined_ticks(s, entries, weight, instances))
    assert list(x) == [10, 14, 20] and list(five) == [0.4, 0.3, 0.2]
    assert np.isnan(one[0]) and one[1] == 0.9
