"""The ``fix`` goal of a correction (docs/design.md §8): the model trains until, replayed from
the start, it keeps clear of the trouble it was heading for, which is what the page checks
after the hand-back; the trainer's default.

A constructed case with real learners: two expert demonstrations of ``simple-dynamic`` (the
3x8 corridor) and an N=1 model that, from start (1, 0), plans into an agent at tick 2 though
waiting is safe. The scripted demonstrator takes over the tick before and drives 4 commands
(12 where the fix must also leave the training starts as they were: trained for the fix alone,
or for the teacher's first command, the model here either runs into the agent again or breaks
2-3 of the 5 training starts and is rolled back). Those two tests (marker ``numerics``) assert
the outcome of learning on this case, which depends on scikit-learn's and numpy's numerics: at
the declared minimum versions the fix breaks 2 of the starts and training on does not repair
them, so the minimum-versions job deselects them; the retry's bookkeeping is checked on a
scripted model everywhere.
"""

from __future__ import annotations

import dataclasses
import types
from pathlib import Path

import pytest

from learch.core.world import initial_world, step
from learch.expert.demonstrator import Demonstrator
from learch.learn.learner import Learch
from learch.teach.corrections import (CorrectionSettings, Goal, correction_goal, fork,
                                      goal_holds, retrain, validate_on)
from learch.teach.fix import FixTarget, check_fix, trouble_ahead
from learch.teach.loop import correction_record
from learch.teach.teacher import Teacher, TeacherSpec
from learch_app.episodes.correct import CorrectEpisode
from learch_app.policies import learch_key
from learch_app.store import AppState
from learch_app.trainer import Trainer, TrainSettings
from waiting import wait_for
from app_stubs import PROBE_SCENARIO, probe_model

SCENARIO = PROBE_SCENARIO


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    scenario, model = probe_model(tmp_path_factory.mktemp("probe"))
    start = scenario.starts[0]
    worlds = [initial_world(scenario, start)]
    trouble = trouble_ahead(model, worlds)
    assert trouble is not None and trouble.kind == "collision"  # the case as built
    while worlds[-1].tick < trouble.tick - 1:
        worlds.append(step(worlds[-1], model.act(worlds[-1])))
    teacher = Teacher(TeacherSpec.parse("demonstrator:smooth:0"), 0)
    demo = correction_record(scenario, start, worlds, len(worlds) - 1, "chosen", teacher, 4,
                             model, 1)
    return scenario, model, demo, trouble


def test_the_fix_target_tells_a_model_that_runs_into_the_trouble_from_one_that_does_not(case):
    scenario, model, demo, trouble = case
    goal = correction_goal(demo, 1, trouble=trouble)
    assert goal.fix == FixTarget(scenario, demo.start, demo.instances_from, trouble)
    assert not goal_holds(model, goal, "fix")  # the model before the correction
    careful = Learch.from_costmap(model.model_, model.feature_set_, safety="shield")
    assert goal_holds(careful, goal, "fix") == check_fix(
        careful, scenario, demo.start, demo.instances_from, trouble, 0).held is True


def test_without_trouble_ahead_the_fix_goal_is_the_first_command(case):
    scenario, model, demo, _ = case
    goal = correction_goal(demo, 1)
    assert goal.fix is None
    first = Goal(1, goal.world, goal.command)
    for candidate in (model, Learch.from_costmap(model.model_, model.feature_set_,
                                                 safety="shield")):
        assert goal_holds(candidate, goal, "fix") == goal_holds(candidate, first, "first")


def test_retraining_for_the_fix_goal_stops_once_the_fix_holds(case):
    scenario, model, demo, trouble = case
    goal = correction_goal(demo, 1, trouble=trouble)
    assert not goal_holds(model, goal, "fix")
    done = retrain(fork(model), [demo], CorrectionSettings(goal="fix", rollback=False),
                   goal=goal)
    assert done.held is True
    assert check_fix(done.model, scenario, demo.start, demo.instances_from, trouble, 0).held
    assert done.handback_iterations <= CorrectionSettings().goal_iter


class Scripted:
    """A fitted model that only counts its iterations (the retry's bookkeeping, whatever the
    learner's numerics)."""

    is_fitted = True

    def __init__(self):
        self.iterations = 0

    def partial_fit(self, demos, n_iter, callback=None):
        self.iterations += n_iter
        return self


class Holds:
    def holds(self, model):
        return True  # the fix holds at once: only the roll-back check decides


@pytest.mark.parametrize("recovers_at, kept", [(12, True), (None, False)])
def test_a_fix_that_breaks_the_starts_trains_on_and_is_checked_again(recovers_at, kept):
    correction = types.SimpleNamespace(source="correction")
    goal = Goal(1, None, "up", fix=Holds())
    checks = []

    def validate(model):  # worse once trained, as before from ``recovers_at`` iterations on
        better = model.iterations == 0 or (recovers_at and model.iterations >= recovers_at)
        checks.append((model.iterations, (5, -2) if better else (3, -4)))
        return checks[-1][1]

    settings = CorrectionSettings(goal="fix", rollback=True)
    done = retrain(Scripted(), [correction], settings, goal=goal, validate=validate)
    assert done.rolled_back is not kept
    trained = [i for i, _ in checks[1:]]
    assert trained == sorted(trained) and len(trained) > 2  # checked each time the fix held
    if kept:
        assert done.model.iterations >= recovers_at and checks[-1][1] == (5, -2)
    else:
        assert max(trained) >= settings.goal_iter  # trained on to the end of the goal's budget


@pytest.mark.numerics
def test_a_fix_that_breaks_training_starts_trains_on_until_it_holds_without_undoing_them(case):
    scenario, model, _, trouble = case
    worlds = [initial_world(scenario, scenario.starts[0])]
    while worlds[-1].tick < trouble.tick - 1:
        worlds.append(step(worlds[-1], model.act(worlds[-1])))
    teacher = Teacher(TeacherSpec.parse("demonstrator:smooth:0"), 0)
    demo = correction_record(scenario, scenario.starts[0], worlds, len(worlds) - 1, "chosen",
                             teacher, 12, model, 1)
    goal = correction_goal(demo, 1, trouble=trouble)
    checks = []

    def validate(candidate):
        checks.append(validate_on(candidate, [scenario]).score())
        return checks[-1]

    done = retrain(fork(model), [demo], CorrectionSettings(goal="fix", rollback=True),
                   goal=goal, validate=validate)
    assert not done.rolled_back and done.held
    assert checks[-1] >= checks[0]  # no worse on the training starts than before
    assert any(score < checks[0] for score in checks[1:-1])  # the case: a fix that broke some


@pytest.mark.numerics
def test_the_page_trains_for_the_fix_and_says_it_held(tmp_path: Path):
    settings = TrainSettings(steps=(1,), initial_iter=10, iter_per_demo=2, batch=2,
                             correction_iter=40)
    assert settings.correction_goal == "fix"
    data = tmp_path / "data"
    state = AppState(data, trainer=Trainer(data / "models", settings))
    state.resume()
    scenario = state.scenario(SCENARIO)
    for seed in range(2):
        state.save(Demonstrator().demonstrate(scenario, seed=seed))
    state.trainer.start()
    try:
        wait_for(state.trainer.idle, 300, "the trainer")
        correct = CorrectEpisode(state, SCENARIO, key=learch_key(1))
        model = state.trainer.snapshot(SCENARIO, 1)
        trouble = trouble_ahead(model, [correct.world])
        assert trouble is not None  # the case as built: trouble ahead of the start
        while correct.world.tick < trouble.tick - 1:
            correct.step()
        correct.take_over()
        assert correct.trouble == trouble
        teacher = Teacher(TeacherSpec.parse("demonstrator:smooth:0"), 0)
        for world in teacher.drive(correct.world, 12)[1:]:
            correct.command(world.last_command)
        correct.hand_back()
        wait_for(correct.poll, 300, "retraining")
        fix = correct.view().fix
        assert fix is not None, (correct.view().verdict, correct.message)
        assert fix.held is True and fix.recurred is None
    finally:
        state.trainer.stop()


def test_trouble_after_the_hand_back_is_not_the_fix_goal(case):
    scenario, _, demo, trouble = case
    assert trouble.tick < demo.handback  # the teacher drove through the trouble
    late = dataclasses.replace(trouble, tick=demo.handback)
    assert correction_goal(demo, 1, trouble=late).fix is None
    assert correction_goal(demo, 1, trouble=trouble).fix is not None
