"""Compare, Correct and the trainer without a browser, over fake learners (learch_app.episodes,
learch_app.trainer)."""

from __future__ import annotations

import dataclasses
import json
import threading

import pytest
from waiting import wait_for

from learch.render.image import waypoints_text
from learch_app.episodes.common import Play, figures
from learch_app.episodes.compare import CompareEpisode
from learch_app.episodes.correct import CorrectEpisode, CorrectPhase
from learch_app.episodes.demonstrate import DemonstrateEpisode
from learch_app.errors import AppError, RefusedCommand
from learch_app.policies import PolicyKey, PolicyKind, learch_key
from learch_app.session import Activity, Session
from learch_app.store import AppState
from learch_app.text import compare_summary, correct_message, markdown_table
from learch_app.trainer import Trainer
from learch.demos import files as demos_io
from learch.expert.demonstrator import Demonstrator
from learch.core.world import valid_commands


from app_fakes import SCENARIO, FakeBaseline, FakeLearner, fake_trainer, state, trained


# ------------------------------------------------------------------------------ Compare


def test_compare_steps_both_sides_from_the_same_start(state):
    demonstrator = PolicyKey(PolicyKind.DEMONSTRATOR)
    compare = CompareEpisode(state, SCENARIO, left=demonstrator, right=demonstrator)
    assert compare.sides[0].worlds[0] == compare.sides[1].worlds[0]
    compare.step()
    assert [len(s.commands) for s in compare.sides] == [1, 1]
    compare.reset()
    assert [len(s.commands) for s in compare.sides] == [0, 0]


def test_compare_play_is_paced_and_stops_at_the_end(state):
    demonstrator = PolicyKey(PolicyKind.DEMONSTRATOR)
    compare = CompareEpisode(state, SCENARIO, left=demonstrator, right=demonstrator)
    compare.speed = 10.0
    compare.toggle_play()
    assert compare.play is Play.PLAYING
    assert compare.advance(100.0)
    assert not compare.advance(100.05)  # a tick is due every 0.1 s only
    assert compare.advance(100.1)
    assert len(compare.sides[0].commands) == 2
    now = 100.1
    while compare.play is Play.PLAYING:
        now += 0.1
        compare.advance(now)
    assert compare.over and all(s.worlds[-1].done for s in compare.sides)
    assert compare_summary(compare.view()).startswith("**End of episode**")


def _table_rows(markdown: str) -> list[list[str]]:
    return [[cell.strip() for cell in line.strip().strip("|").split("|")]
            for line in markdown.splitlines() if line.startswith("|")]


def test_markdown_tables_align_headers_with_values():
    """Regression: tables without alignment markers put centred headers over left-aligned
    values (the Correct tab's "at tick / you / model before / model after")."""
    rows = _table_rows(markdown_table(["at tick", "you", "model before"], [(3, "up", "right")]))
    assert rows[1] == [":---"] * 3
    assert [len(r) for r in rows] == [3, 3, 3] and rows[2] == ["3", "up", "right"]


def test_summary_table_is_aligned_and_ends_with_a_verdict(state):
    demonstrator = PolicyKey(PolicyKind.DEMONSTRATOR)
    compare = CompareEpisode(state, SCENARIO, left=demonstrator, right=demonstrator)
    rows = _table_rows(compare_summary(compare.view()))
    assert rows[1] == [":---"] * 3 and all(len(r) == 3 for r in rows)
    assert "reached the last waypoint" not in compare_summary(compare.view())
    while not compare.over:
        compare.step()
    ticks = compare.sides[0].worlds[-1].tick
    assert compare_summary(compare.view()).count(f"reached the last waypoint at tick {ticks}") == 2


def test_header_and_figures_use_the_same_waypoint_words(state):
    """Regression: the world header said "waypoint 5/6" (the active one) while the figures
    said "waypoints 4/6" (the reached ones)."""
    scenario = state.scenario("complex")
    n = len(scenario.waypoints)
    demo = Demonstrator().demonstrate(scenario)
    worlds = demo.worlds()
    first = next(i for i, w in enumerate(worlds) if w.waypoint_index == 1)
    fig = figures(worlds[: first + 1])
    assert waypoints_text(fig.waypoints, fig.n_waypoints) == f"reached 1/{n} waypoints, next 2"
    compare = CompareEpisode(state, "complex")
    compare.sides[0].worlds = worlds[: first + 1]
    compare.sides[0].commands = list(demo.commands[:first])
    row = next(r for r in _table_rows(compare_summary(compare.view())) if r[0] == "waypoints reached")
    assert row[1] == f"1/{n}"
    assert waypoints_text(n, n) == f"reached {n}/{n} waypoints"


def test_download_of_a_vanished_file_is_refused(state):
    entry = state.save(Demonstrator().demonstrate(state.scenario(SCENARIO)))
    (state.demos_dir / entry.name).unlink()
    with pytest.raises(AppError, match="cannot be read"):
        state.read(entry.name)


def test_compare_side_without_a_model(state):
    compare = CompareEpisode(state, SCENARIO)  # no trainer: no LEARCH model
    assert all(side.policy is None for side in compare.sides)
    compare.step()
    assert "no model trained yet" in compare_summary(compare.view())


def test_compare_uses_trained_models(trained):
    compare = CompareEpisode(trained, SCENARIO)
    assert all(isinstance(side.policy, FakeLearner) for side in compare.sides)
    assert {side.policy.n_steps for side in compare.sides} == {1, 5}
    compare.set_policy(0, PolicyKey(PolicyKind.BASELINE))
    assert isinstance(compare.sides[0].policy, FakeBaseline)


# ------------------------------------------------------------------------------ Correct


def test_correction_is_saved_and_retrained(trained):
    correct = CorrectEpisode(trained, SCENARIO, key=learch_key(1))
    correct.step()
    correct.step()
    correct.take_over()
    assert correct.phase is CorrectPhase.TAKEN_OVER and correct.takeover == 2
    before = correct.before
    human = next(c for c in valid_commands(correct.world) if c != before)
    correct.command(human)
    entry = correct.hand_back()
    demo = demos_io.load_demonstration(trained.demos_dir / entry.name)
    assert demo.source == "correction" and demo.instances_from == 2
    assert demo.commands[2] == human and len(demo.commands) == 3
    assert correct.phase is CorrectPhase.RETRAINING
    wait_for(lambda: correct.poll())
    assert correct.phase is CorrectPhase.RETRAINED
    assert correct.retrained.before == before and correct.retrained.after == human
    assert "changed" in correct_message(correct.message)
    assert correct.world.tick == 2  # back at the take-over tick; the new model drives on
    correct.step()
    assert correct.commands[2] == human


def test_unmet_correction_goal_ends_after_correction_iter(tmp_path):
    trainer = fake_trainer(tmp_path / "data" / "models", steps=(1,), correction_iter=6)
    state = AppState(tmp_path / "data", trainer=trainer)
    state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0))
    trainer.start()
    try:
        wait_for(trainer.idle)
        correct = CorrectEpisode(state, SCENARIO, key=learch_key(1))
        before = trainer.status(SCENARIO)[0].iterations
        correct.take_over()
        correct.command("stop")
        trainer.set_paused(True)  # a batch may still be running: wait until none is
        wait_for(lambda: not any(s.busy for s in trainer.status(SCENARIO)))
        correct.hand_back()
        slot = trainer._slots[(SCENARIO, 1)]
        unreachable = dataclasses.replace(slot.goal.goal, command="never")
        slot.goal = dataclasses.replace(slot.goal, goal=unreachable, left=6)
        trainer.set_paused(False)
        wait_for(lambda: correct.poll())
        assert trainer.status(SCENARIO)[0].iterations - before >= 6
    finally:
        trainer.stop()


class GatedLearner(FakeLearner):
    """A FakeLearner whose batches wait for ``gate`` (when set): the test lets one through."""

    gate: threading.Semaphore | None = None

    def partial_fit(self, demos, n_iter=1, callback=None):
        if n_iter > 0 and GatedLearner.gate is not None:
            assert GatedLearner.gate.acquire(timeout=60)
        return super().partial_fit(demos, n_iter, callback)


def test_retraining_shows_the_iteration_reached_of_the_most_it_may_take(tmp_path):
    from learch_app import text

    trainer = fake_trainer(tmp_path / "data" / "models", steps=(1,), learner=GatedLearner,
                           correction_iter=6)
    state = AppState(tmp_path / "data", trainer=trainer)
    state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0))
    trainer.start()
    try:
        wait_for(trainer.idle)
        correct = CorrectEpisode(state, SCENARIO, key=learch_key(1))
        correct.take_over()
        correct.command("stop")
        trainer.set_paused(True)
        wait_for(lambda: not any(s.busy for s in trainer.status(SCENARIO)))
        GatedLearner.gate = threading.Semaphore(0)
        correct.hand_back()
        slot = trainer._slots[(SCENARIO, 1)]
        unreachable = dataclasses.replace(slot.goal.goal, command="never")
        slot.goal = dataclasses.replace(slot.goal, goal=unreachable)  # it takes all 6
        assert correct.view().retraining.correction == (0, 6)
        trainer.set_paused(False)

        def shown(trained: int) -> bool:  # a batch after ``trained`` iterations is running
            status = correct.view().retraining
            return status.busy and status.correction == (trained, 6)

        for trained in (0, 2, 4):  # batches of 2
            wait_for(lambda: shown(trained), 30, f"the batch after {trained}")
            line = f"retraining: iteration {trained + 1} of at most 6"
            assert f"**{line.capitalize()}" in text.correct_status(correct.view())
            assert line in text.train_status(SCENARIO, trainer.status(SCENARIO), False)
            GatedLearner.gate.release()
        wait_for(lambda: correct.poll(), 30, "the retrain")
        assert correct.view().retraining is None
        assert "of at most" not in text.correct_status(correct.view())
        assert "of at most" not in text.train_status(SCENARIO, trainer.status(SCENARIO), False)
    finally:
        GatedLearner.gate = None
        trainer.stop()


def test_short_correction_is_extended_to_n(trained):
    correct = CorrectEpisode(trained, SCENARIO, key=learch_key(5))
    correct.take_over()
    correct.command("up")
    entry = correct.hand_back()
    demo = demos_io.load_demonstration(trained.demos_dir / entry.name)
    assert demo.instances_from == 0 and len(demo.commands) == 5
    assert demo.commands[0] == "up"
    assert "shorter than N=5" in correct_message(correct.message)


def test_correct_refuses_commands_before_take_over(trained):
    correct = CorrectEpisode(trained, SCENARIO)
    with pytest.raises(RefusedCommand, match="Take over"):
        correct.command("up")
    correct.take_over()
    with pytest.raises(RefusedCommand, match="at least one command"):
        correct.hand_back()
    with pytest.raises(RefusedCommand, match="hand back"):
        correct.step()


def test_keys_drive_correct_only_while_taken_over(trained):
    """The keys drive the activity shown (Demonstrate; Correct once taken over), and no
    episode the page does not show (a user on Compare moved the hidden Demonstrate robot)."""
    session = Session(trained, SCENARIO)
    assert session.key_command("up") is Activity.DEMONSTRATE
    session.show(Activity.CORRECT)
    with pytest.raises(RefusedCommand, match="Take over"):
        session.key_command("up")
    session.correct.take_over()
    assert session.key_command("up") is Activity.CORRECT
    assert session.key_undo() is Activity.CORRECT
    assert session.demonstrate.commands == ["up"] and session.correct.commands == []
    for hidden in (Activity.COMPARE, Activity.TRAIN):
        session.show(hidden)
        with pytest.raises(RefusedCommand, match="Demonstrate and Correct"):
            session.key_command("up")
        with pytest.raises(RefusedCommand):
            session.key_undo()
    assert session.demonstrate.commands == ["up"] and session.correct.commands == []
    assert [len(s.commands) for s in session.compare.sides] == [0, 0]


# ------------------------------------------------------------------------------ Trainer


def test_trainer_trains_saves_and_resumes(trained, tmp_path):
    trainer = trained.trainer
    status = {s.n: s for s in trainer.status(SCENARIO)}
    assert set(status) == {1, 5}
    assert all(s.iterations >= 4 and s.demonstrations == 2 for s in status.values())
    model_file = trained.models_dir / SCENARIO / "learch-n5.json"
    assert model_file.is_file()
    seen = json.loads(model_file.with_suffix(".state.json").read_text())["seen"]
    assert sorted(seen) == sorted(e.name for e in trained.entries())
    # a new demonstration joins and training continues
    before = status[5].iterations
    episode = DemonstrateEpisode(trained, SCENARIO)
    episode.command("up")
    episode.finish()
    wait_for(trainer.idle)
    after = {s.n: s for s in trainer.status(SCENARIO)}
    assert after[5].iterations > before and after[5].demonstrations == 3
    # the next start loads the models with their history and what they have seen
    again = fake_trainer(trained.models_dir)
    again.load_saved(SCENARIO, {e.name: e.demo for e in trained.entries()})
    resumed = {s.n: s for s in again.status(SCENARIO)}
    assert resumed[5].iterations == after[5].iterations
    assert resumed[5].pending == 0 and again.idle() is False  # the baseline is refitted
    assert again.snapshot(SCENARIO, 5) is not None


def test_trainer_steps_can_change(trained):
    trainer = trained.trainer
    trainer.set_steps([2])
    wait_for(trainer.idle)
    assert trainer.snapshot(SCENARIO, 2) is not None
    assert [s.n for s in trainer.status(SCENARIO)] == [2]
    with pytest.raises(ValueError):
        trainer.set_steps([0, 6])


def test_snapshot_is_a_copy(trained):
    trainer = trained.trainer
    first = trainer.snapshot(SCENARIO, 1)
    trainer.train_more(SCENARIO, 2)
    wait_for(trainer.idle)
    second = trainer.snapshot(SCENARIO, 1)
    assert second is not first and first.iterations < second.iterations


def test_live_figures_match_the_evaluation_of_the_same_episode():
    """The Compare tab's figures and `learch-nav eval` use one definition of each metric."""
    from learch.evaluation.episodes import rollout_policy
    from learch.core.scenario import load_scenario

    class Zigzag:
        def act(self, world):
            valid = valid_commands(world)
            return valid[world.tick % len(valid)]

    episode = rollout_policy(Zigzag(), load_scenario("trap"), max_ticks=30)
    worlds = episode.worlds()
    live = figures(worlds)
    assert (live.tick, live.collisions, live.direction_changes, live.longest_stall, live.stuck) == (
        episode.ticks, episode.collisions, episode.direction_changes, episode.longest_stall,
        episode.stuck,
    )


