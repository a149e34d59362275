"""Sessions, episodes, shared data and the trainer, without a browser (learch_app.session,
learch_app.episodes, learch_app.store, learch_app.trainer)."""

from __future__ import annotations

import dataclasses
import json
import threading
from pathlib import Path

import pytest
from app_stubs import endless_demonstration
from waiting import wait_for

from learch.render.image import waypoints_text
from learch_app.episodes.common import Play, StartMode, figures
from learch_app.episodes.compare import CompareEpisode
from learch_app.episodes.correct import CorrectEpisode, CorrectPhase
from learch_app.episodes.demonstrate import DemonstrateEpisode, DemoPhase
from learch_app.errors import AppError, RefusedCommand, UploadError
from learch_app.policies import PolicyKey, PolicyKind, learch_key
from learch_app.session import Activity, Session
from learch_app.store import AppState
from learch_app.text import compare_summary, correct_message, markdown_table
from learch_app.trainer import Trainer, TrainSettings
from learch.demos import files as demos_io
from learch.expert.demonstrator import Demonstrator
from learch.core.world import initial_world, valid_commands

SCENARIO = "simple-dynamic"  # 3x8, no 'down', horizon 30


class FakeRecord:
    def __init__(self, i, n_instances):
        self.classifier_error = 0.5 / (i + 1)
        self.error_with_loss = 0.6 / (i + 1)
        self.error_without_loss = 0.4 / (i + 1)
        self.refined = False
        self.updated = True
        self.n_instances = n_instances
        self.seconds = 0.001


class FakeLearner:
    """Remembers the demonstrated command of every world it was shown (later ones win)."""

    def __init__(self, n_steps=1):
        self.n_steps = n_steps
        self.table: dict = {}
        self.iterations = 0
        self.instances = 0

    def partial_fit(self, demos, n_iter=1, callback=None):
        for demo in demos:
            worlds = demo.worlds()
            for t in range(demo.instances_from, len(demo.commands)):
                self.table[worlds[t].key()] = demo.commands[t]
                self.instances += 1
        for _ in range(n_iter):
            if callback is not None:
                callback(FakeRecord(self.iterations, self.instances))
            self.iterations += 1
        return self

    def act(self, world):
        command = self.table.get(world.key())
        return command if command in valid_commands(world) else valid_commands(world)[0]

    def save(self, path):
        table = [[key, command] for key, command in self.table.items()]
        Path(path).write_text(json.dumps({"n": self.n_steps, "iterations": self.iterations,
                                          "table": table}))

    @classmethod
    def load(cls, path):
        data = json.loads(Path(path).read_text())
        model = cls(data["n"])
        model.iterations = data["iterations"]
        model.table = {_tuples(key): command for key, command in data["table"]}
        return model


def _tuples(value):
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


class SlowLearner(FakeLearner):
    """Learns a world's command only after 6 more iterations (several batches of 2)."""

    def __init__(self, n_steps=1):
        super().__init__(n_steps)
        self.waiting: list = []

    def partial_fit(self, demos, n_iter=1, callback=None):
        learnt = FakeLearner(self.n_steps).partial_fit(demos, n_iter=0).table
        self.waiting.append((self.iterations + 6, learnt))
        super().partial_fit([], n_iter=n_iter, callback=callback)
        for due, table in self.waiting:
            if due <= self.iterations:
                self.table.update(table)
        self.waiting = [(due, t) for due, t in self.waiting if due > self.iterations]
        return self


class FakeBaseline:
    def fit(self, demos):
        self.n = len(list(demos))
        return self

    def act(self, world):
        return valid_commands(world)[0]

    def save(self, path):
        Path(path).write_text("{}")

    @classmethod
    def load(cls, path):
        return cls()


def fake_trainer(models_dir, steps=(1, 5), batch=2, learner=FakeLearner, correction_iter=20):
    # corrections are kept: the roll-back drives the real learner (tests/test_app_rollback.py)
    return Trainer(
        models_dir,
        TrainSettings(steps=steps, initial_iter=4, iter_per_demo=2, batch=batch,
                      correction_iter=correction_iter, correction_rollback=False),
        make_learner=lambda n, settings: learner(n),
        load_learner=FakeLearner.load,
        make_baseline=FakeBaseline,
    )


@pytest.fixture
def state(tmp_path):
    return AppState(tmp_path / "data")


@pytest.fixture(params=[FakeLearner, SlowLearner], ids=["fast", "slow"])
def trained(tmp_path, request):
    """An AppState with a running fake trainer and two expert demonstrations."""
    trainer = fake_trainer(tmp_path / "data" / "models", learner=request.param)
    state = AppState(tmp_path / "data", trainer=trainer)
    scenario = state.scenario(SCENARIO)
    for seed in range(2):
        state.save(Demonstrator().demonstrate(scenario, seed=seed))
    trainer.start()
    wait_for(trainer.idle)
    yield state
    trainer.stop()


def expert_commands(state, start=None):
    scenario = state.scenario(SCENARIO)
    return Demonstrator().demonstrate(scenario, start=start or scenario.starts[0]).commands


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


# ------------------------------------------------------------------------------ hardening


@pytest.fixture
def no_replay(monkeypatch):
    """The demonstration loader's replay and scenario resolution fail the test if reached."""
    import learch.demos.checks as checks

    def forbidden(*args, **kwargs):
        raise AssertionError("the loader was reached")

    monkeypatch.setattr(checks, "step", forbidden)
    monkeypatch.setattr(checks, "load_scenario", forbidden)


def test_upload_longer_than_the_horizon_is_refused_before_any_replay(state, no_replay):
    scenario = state.scenario(SCENARIO)
    data = endless_demonstration(scenario, 2_000)
    with pytest.raises(UploadError, match=r"endless.json: commands: 2000 commands, more than "
                                          r"the horizon of scenario 'simple-dynamic' \(30"):
        state.upload("endless.json", data)
    assert state.entries() == [] and not list(state.demos_dir.iterdir())


def test_upload_of_exactly_the_horizon_is_accepted(state):
    scenario = state.scenario(SCENARIO)
    entry = state.upload("full.json", endless_demonstration(scenario, scenario.horizon))
    assert len(entry.demo.commands) == scenario.horizon


def test_saved_file_longer_than_the_horizon_is_set_aside_at_start(state, no_replay):
    scenario = state.scenario(SCENARIO)
    (state.demos_dir / "endless.json").write_bytes(endless_demonstration(scenario, 2_000))
    again = AppState(state.data_dir)
    assert again.entries() == []
    assert not (state.demos_dir / "endless.json").exists()
    (aside,) = [p.name for p in state.demos_dir.iterdir()]
    assert aside.startswith("endless.json.bad-")
    assert len(again.warnings) == 1 and "2000 commands" in again.warnings[0]
    assert aside in again.warnings[0]
    assert AppState(state.data_dir).warnings == []  # set aside: the next start is clean


def _named_scenario(state, name: str, path) -> bytes:
    """A real demonstration file whose ``scenario`` is ``name`` and ``scenario_path`` is
    ``path``."""
    demo = Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0)
    doc = demos_io.demonstration_to_dict(demo)
    doc.update(scenario=name, scenario_path=path)
    return (json.dumps(doc) + "\n").encode("utf-8")


def _outside_paths(tmp_path, state):
    secret = tmp_path / "secret.yaml"
    secret.write_text((Path(state.scenario(SCENARIO).source).read_text()
                       .replace("simple-dynamic", "secret-name")))
    link = state.data_dir / "link.yaml"
    link.symlink_to(secret)
    return {
        "an existing file": "/etc/passwd",
        "a missing file": "/nonexistent/learch/x.yaml",
        "a valid scenario outside": str(secret),
        "a link out of the data folder": str(link),
        "a way out of the data folder": str(state.data_dir / ".." / "secret.yaml"),
        "a folder": str(tmp_path),
        "a very long path": "/" + "a" * 5000,
        "not a string": 7,
    }


def test_upload_naming_a_path_outside_is_refused_with_one_message(state, tmp_path, no_replay):
    messages = set()
    for what, path in _outside_paths(tmp_path, state).items():
        with pytest.raises(UploadError) as refused:
            state.upload("mine.json", _named_scenario(state, "mine", path))
        message = str(refused.value)
        assert "secret" not in message and "passwd" not in message, what
        messages.add(message)
    assert messages == {"mine.json: scenario_path: refused (an uploaded demonstration may "
                        "name a bundled scenario or a scenario file in the app's data folder)"}
    assert state.entries() == []


def test_upload_may_name_a_scenario_file_in_the_data_folder(state):
    from learch.core.scenario import load_scenario

    folder = state.data_dir / "scenarios"
    folder.mkdir()
    text = Path(state.scenario(SCENARIO).source).read_text().replace(
        "simple-dynamic", "mine")
    (folder / "mine.yaml").write_text(text)
    scenario = load_scenario(folder / "mine.yaml")
    demo = Demonstrator().demonstrate(scenario, seed=0)
    entry = state.upload("mine.yaml", demos_io.dumps(demo))
    assert entry.scenario == "mine" and entry.demo.commands == demo.commands
    assert [e.name for e in AppState(state.data_dir).entries()] == [entry.name]


def test_upload_of_a_scenario_file_says_so(state):
    source = Path(state.scenario(SCENARIO).source)
    with pytest.raises(UploadError, match="simple-dynamic.yaml: this is a scenario file, not "
                                          "a demonstration"):
        state.upload(source.name, source.read_bytes())


@pytest.mark.parametrize("content", [
    "[1, 2]", '{"seen": 5}', '{"seen": [1, 2]}', '{"history": [1]}',
    '{"history": [{"n_instances": "many"}]}', '{"history": [{"seconds": NaN}]}',
    '{"seen": [], "history": {"a": 1}}', "[" * 5000 + "]" * 5000,
], ids=["list", "seen-int", "seen-ints", "history-int", "history-text", "nan", "history-map",
        "deep"])
def test_a_malformed_state_file_is_set_aside_and_the_model_trains_afresh(
        trained, caplog, content):
    import logging

    models = trained.models_dir / SCENARIO
    state_file = models / "learch-n1.state.json"
    state_file.write_text(content)
    again = fake_trainer(trained.models_dir)
    with caplog.at_level(logging.WARNING, logger="learch_app.trainer"):
        again.load_saved(SCENARIO, {e.name: e.demo for e in trained.entries()})
    resumed = {s.n: s for s in again.status(SCENARIO)}
    assert resumed[1].iterations == 0 and resumed[1].pending == 2  # afresh
    assert resumed[5].iterations > 0 and resumed[5].pending == 0  # untouched
    assert not state_file.exists()
    assert len(list(models.glob("learch-n1.state.json.bad-*"))) == 1
    assert any("learch-n1.state.json" in r.getMessage() and "set aside" in r.getMessage()
               for r in caplog.records)


@pytest.fixture
def no_loader(monkeypatch):
    """The demonstration loader fails the test if it is reached at all."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the loader was reached")

    monkeypatch.setattr(demos_io, "loads", forbidden)


def test_a_large_upload_reaches_no_loader(state, no_loader):
    demo = Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0)
    padded = demos_io.dumps(demo) + b"# padding\n" * 10_000
    with pytest.raises(UploadError, match=r"big.yaml: file too large for a demonstration of "
                                          r"scenario 'simple-dynamic' \(100\d+ bytes, at most "
                                          r"4126\)"):
        state.upload("big.yaml", padded)
    junk = b"[" + b"1, " * 80_000 + b"\n"  # not a mapping: the one (bounded) reading refuses it
    with pytest.raises(UploadError, match=r"junk.yaml: not valid YAML or JSON.*more than 10,000 values"):
        state.upload("junk.yaml", junk)
    with pytest.raises(UploadError, match=r"huge.yaml: file too large \(900002 bytes, at most "
                                          r"262144\)"):
        state.upload("huge.yaml", b"[" + b"1, " * 300_000 + b"\n")
    assert state.entries() == []
