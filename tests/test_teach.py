"""The teaching loop (learch.teach): determinism, fix and regression rates on a world where the
answer is known, the correction handling the trainer shares, and ``learch-nav teach``."""

from __future__ import annotations

import subprocess
import sys

import pytest

from learch.core.scenario import parse_scenario
from learch.core.world import initial_world, step
from learch.teach import loop
from learch.teach.corrections import CorrectionSettings, Goal, GoalState, copies, retrain
from learch.teach.loop import TeachSettings, TestSet, rates, run_session
from learch.teach.report import at_ticks, csv_text
from learch.teach.teacher import Teacher, TeacherSpec, trouble
from small_worlds import BLOCKED_ROW, OPEN_ROW

BLOCKED = parse_scenario(BLOCKED_ROW)
OPEN = parse_scenario(OPEN_ROW)


class Memorising:
    """A learner that takes the demonstrated command in every world it was shown and goes
    ``right`` elsewhere; ``forgets`` on a held-out world after its first correction (stops)."""

    def __init__(self, forgets: bool = False):
        self.table: dict = {}
        self.forgets = forgets
        self.corrected = False
        self.is_fitted = False

    def partial_fit(self, demos, n_iter=1, callback=None):
        for demo in demos:
            worlds = demo.worlds()
            self.corrected |= demo.source == "correction"
            if self.forgets and demo.source == "correction":
                continue
            for t in range(demo.instances_from, len(demo.commands)):
                self.table[worlds[t].key()] = demo.commands[t]
        self.is_fitted = True
        return self

    def act(self, world):
        if self.forgets and self.corrected and world.scenario.name == "open-row":
            return "stop"
        return self.table.get(world.key(), "right")


def _session(monkeypatch, forgets: bool):
    monkeypatch.setattr(loop, "make_model", lambda learner, n, seed: Memorising(forgets))
    # Seed demonstrations that never pass the sitter: the learner drives right into it.
    monkeypatch.setattr(loop, "whole_demo", lambda teacher, scenarios, seed, i: _short_demo())
    # the rates as measured, every correction kept (the roll-back has a test of its own)
    settings = TeachSettings(budget=40, seed_demos=1, steps=1, takeover_ticks=10,
                             max_rounds=1, corrections=CorrectionSettings(rollback=False))
    return run_session([BLOCKED], [TestSet("open", OPEN, OPEN.starts)], TeacherSpec(),
                       "corrections", "paper", 0, settings)


def _short_demo():
    from learch.demos.record import Demonstration

    return Demonstration(scenario=BLOCKED, start=(0, 1), commands=("right",),
                         created=loop.CREATED)


def test_a_correction_that_sticks_is_fixed_and_does_not_regress(monkeypatch):
    result = _session(monkeypatch, forgets=False)
    (correction,) = result.corrections
    assert correction["takeover"] == 2  # stepped back to the colliding command
    assert correction["reason"] == "chosen"
    assert rates(result.corrections) == {"corrections": 1, "fix_rate": 1.0,
                                         "regression_rate": 0.0}


def test_a_correction_that_is_forgotten_is_not_fixed_and_regresses(monkeypatch):
    result = _session(monkeypatch, forgets=True)
    assert rates(result.corrections) == {"corrections": 1, "fix_rate": 0.0,
                                         "regression_rate": 1.0}
    assert result.rows[1]["success_rate"] < result.rows[0]["success_rate"]


def test_trouble_finds_the_collision_and_the_stall():
    worlds = [initial_world(BLOCKED, (0, 0))]
    for command in ("right", "right", "right", "up") + ("stop",) * 6:
        worlds.append(step(worlds[-1], command))
    found = trouble(worlds, stall_ticks=6)
    assert [(t.kind, t.tick, t.seen) for t in found] == [("collision", 2, 3), ("stall", 4, 10)]


def test_teacher_drives_round_the_sitter():
    worlds = Teacher(TeacherSpec(), 0).drive(initial_world(BLOCKED, (2, 0)), 12)
    assert worlds[-1].done and worlds[-1].collisions == 0


def test_goal_state_ends_when_the_goal_holds_or_time_is_up():
    world = initial_world(BLOCKED, (0, 0))
    goal = GoalState(Goal(1, world, "up"), ticket=3, left=20)

    class Fixed:
        def __init__(self, command):
            self.command = command

        def act(self, w):
            return self.command

    assert goal.after(Fixed("up"), 10) is None
    assert goal.after(Fixed("right"), 10).left == 10
    assert goal.after(Fixed("right"), 20) is None


def test_retrain_trains_until_the_goal_holds():
    from learch.demos.record import Demonstration

    class Slow(Memorising):
        """Takes the correction only after 30 iterations."""

        iterations = 0

        def partial_fit(self, demos, n_iter=1, callback=None):
            self.iterations += n_iter
            self.pending = getattr(self, "pending", []) + list(demos)
            if self.iterations >= 30:
                super().partial_fit(self.pending)
            self.is_fitted = True
            return self

    demo = Demonstration(scenario=BLOCKED, start=(0, 0), commands=("right", "right", "up"),
                         source="correction", instances_from=2, handback=3)
    assert copies(demo, 25) == 25
    model = Slow().partial_fit([])
    done = retrain(model, [demo], CorrectionSettings(weight=1, batch=10, iter_per_demo=10),
                   goal=Goal(1, demo.worlds()[2], "up"))
    assert done.held and done.iterations == 30


def test_same_seeds_same_csv():
    settings = TeachSettings(budget=40, seed_demos=1, steps=2, takeover_ticks=4,
                             max_rounds=2, corrections=CorrectionSettings(
                                 weight=3, batch=2, iter_per_demo=2, initial_iter=4,
                                 goal_iter=4))
    tests = [TestSet("open", OPEN, OPEN.starts)]

    def run():
        rows = []
        for protocol in ("demos", "corrections", "asked"):
            rows += run_session([BLOCKED], tests, TeacherSpec("smooth", 0.2), protocol,
                                "paper", 1, settings).rows
        return csv_text(rows)

    first = run()
    assert first == run()
    assert first.splitlines()[0] == ",".join(loop.COLUMNS)
    assert len(first.splitlines()) > 3


def test_table_reads_curves_at_fractions_of_the_budget():
    rows = [{"protocol": "demos", "learner": "paper", "seed": 0, "round": r,
             "teacher_ticks": ticks, "success_rate": s, "collisions": 0.0,
             "avoidable_collisions": 0.0}
            for r, (ticks, s) in enumerate([(10, 0.0), (50, 0.5), (100, 1.0)])]
    table = at_ticks(rows, {0: 100}, (0.25, 0.5, 1.0))
    assert [r["success_rate"] for r in table] == [0.0, 0.5, 1.0]


@pytest.mark.parametrize("argv, words", [
    (["--budget", "0"], "--budget: must be at least 1"),
    (["--budget", "50", "--teacher", "robot"], "--teacher"),
    (["--budget", "50", "--teacher", "demonstrator:smooth:2"], "noise"),
    (["--budget", "50", "--protocol", "guess"], "invalid choice"),
    (["--budget", "50", "--scenario", "no-such-world"], "no-such-world"),
])
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, argv, words):
    command = [sys.executable, "-m", "learch", "teach", "--scenario", "simple-dynamic",
               "--out", str(tmp_path / "out"), *argv]
    if argv.count("--scenario"):
        command[4:6] = []
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and words in done.stderr


class Breaks(Memorising):
    """Does worse on its validation after any correction (``broken``)."""

    broken = False

    def partial_fit(self, demos, n_iter=1, callback=None):
        super().partial_fit(demos, n_iter, callback)
        self.broken = self.broken or any(d.source == "correction" for d in demos)
        return self


@pytest.mark.parametrize("rollback", [True, False])
def test_a_correction_that_breaks_validation_is_rolled_back(rollback):
    from learch.demos.record import Demonstration

    model = Breaks().partial_fit([_short_demo()])
    demo = Demonstration(scenario=BLOCKED, start=(0, 0), commands=("right", "right", "up"),
                         source="correction", instances_from=2, handback=3)
    done = retrain(model, [demo], CorrectionSettings(weight=1, rollback=rollback),
                   goal=Goal(1, demo.worlds()[2], "up"),
                   validate=lambda m: (0,) if m.broken else (1,))
    assert done.rolled_back is rollback
    assert done.model.broken is not rollback
    assert model.broken is False or not rollback  # the model before is never changed


def test_a_session_rolls_back_the_correction_that_breaks_training_starts(monkeypatch):
    # The forgetting learner regresses on the held-out world after its correction; a
    # validation on the training starts that sees it (here: a corrected model scores worse)
    # rolls the correction back, and the held-out row does not fall.
    monkeypatch.setattr(loop, "validation_score",
                        lambda model, scenarios, max_ticks: (0,) if model.corrected else (1,))
    monkeypatch.setattr(loop, "make_model", lambda learner, n, seed: Memorising(True))
    monkeypatch.setattr(loop, "whole_demo", lambda teacher, scenarios, seed, i: _short_demo())
    settings = TeachSettings(budget=40, seed_demos=1, steps=1, takeover_ticks=10, max_rounds=1,
                             corrections=CorrectionSettings(rollback=True))
    result = run_session([BLOCKED], [TestSet("open", OPEN, OPEN.starts)], TeacherSpec(),
                         "corrections", "paper", 0, settings)
    (correction,) = result.corrections
    assert correction["rolled_back"] and not correction["regressed"]
    assert result.rows[1]["success_rate"] == result.rows[0]["success_rate"]
