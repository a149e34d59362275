"""The headless teaching loop: a teacher, a learner, a protocol, rounds against teacher effort
(docs/design.md §8; ``learch-nav teach``).

A *session* (:func:`run_session`) is one protocol, one learner and one seed. It starts from the
same ``seed_demos`` whole demonstrations of every training scenario (start ``i`` of a scenario
is ``starts[(seed + i) % len(starts)]``; the demonstrator's noise seed comes from ``seed``,
the scenario and ``i``), whatever the protocol, and their ticks count. Then, round by round,
until the budget of teacher ticks is spent (or ``max_rounds``, or nothing is left to correct):

* ``demos``: the next whole demonstration (the same sequence of starts); a demonstration that
  would overrun the budget is not made.
* ``corrections``: the learned policy drives from the training starts in turn (watching costs
  nothing). **Take-over rule**: the teacher watches until it *sees* trouble
  (:func:`learch.teach.teacher.trouble`: an avoidable collision, seen the tick after it
  happened; a stall, seen once it has lasted ``stall_ticks``), then steps the timeline back, as
  the page's timeline allows, to the tick where the trouble began (the tick of the colliding
  command; the first tick of the stall) and takes over there.
* ``asked``: the policy drives and a :class:`learch.teach.help.HelpMonitor` is asked before
  every command; the teacher takes over at the first tick the robot asks for help, before any
  trouble, and only there.

A take-over lasts ``takeover_ticks`` teacher commands (fewer if the episode ends or the budget
runs out); the record is what the page's Correct saves (the episode from tick 0,
``instances_from`` the take-over tick, ``handback``, the model's own commands appended up to N
teacher commands) and it retrains through :func:`learch.teach.corrections.retrain`, the
trainer's correction handling. A start where the policy neither stumbles nor asks is passed;
when every start is passed in a row the session ends early.

After every round the model is evaluated on the held-out tests (:class:`TestSet`, never a
start used to choose anything); a correction round also replays the corrected episode from
its start with the retrained model: the correction is *fixed* when no trouble begins at a tick
from the take-over up to the hand-back plus ``stall_ticks``; it *regressed* when held-out
success fell or collisions rose against the round before.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, Sequence

import numpy as np

from learch.core.errors import UserError
from learch.core.scenario import Scenario
from learch.core.world import Position, World, initial_world, step
from learch.demos.record import Demonstration
from learch.evaluation.episodes import rollout_policy
from learch.teach.corrections import CorrectionSettings, correction_goal, retrain, validate_on
from learch.teach.fix import trouble_ahead
from learch.teach.teacher import DEFAULT_STALL_TICKS, Teacher, TeacherSpec, trouble

PROTOCOLS = ("demos", "corrections", "asked")
LEARNERS: dict[str, dict] = {
    "paper": {},
    "safe": {"cost": "shared", "feature_set": "window+control+goal-route+turn",
             "safety": "shield"},
}
"""``--learner``: the options of the models (the page's ``serve --learner``)."""
METRICS = ("success_rate", "collisions", "avoidable_collisions", "stuck_rate",
           "direction_changes")
COLUMNS = ("protocol", "learner", "seed", "round", "teacher_ticks") + METRICS
"""teach.csv, in this order."""
CREATED = "1970-01-01T00:00:00+00:00"
"""The creation time of the loop's records (a session is a function of its arguments)."""


@dataclasses.dataclass(frozen=True)
class TestSet:
    """Held-out episodes: ``scenario`` from each of ``starts``."""

    __test__ = False  # not a pytest class

    label: str
    scenario: Scenario
    starts: tuple[Position, ...]


@dataclasses.dataclass(frozen=True)
class TeachSettings:
    budget: int
    """Teacher ticks, the seed demonstrations' included."""
    budget_demos: int | None = None
    """If given, the budget is instead the ticks of the session's first ``budget_demos`` whole
    demonstrations per scenario (the ``demos`` protocol's, so it spends it exactly)."""
    seed_demos: int = 2
    steps: int = 5
    takeover_ticks: int = 12
    stall_ticks: int = DEFAULT_STALL_TICKS
    max_ticks: int | None = None
    """Episode length limit when the policy drives and in the tests (``None``: horizon)."""
    max_rounds: int | None = None
    corrections: CorrectionSettings = CorrectionSettings()


@dataclasses.dataclass(frozen=True)
class SessionResult:
    rows: list[dict]
    """One per round (:data:`COLUMNS`)."""
    corrections: list[dict]
    """One per correction: round, take-over, hand-back, reason, fixed, regressed, held,
    rolled_back, retrain seconds and iterations."""
    help: dict | None = None
    """``asked``: the help signal of the last model scored on the held-out tests (requests,
    true requests, trouble events, events caught, ticks; :mod:`learch.teach.help_scores`)."""


def make_model(learner: str, n: int, seed: int):
    """The one place the loop builds a learner (``paper`` or ``safe``, :data:`LEARNERS`)."""
    from learch.learn.learner import Learch

    if learner not in LEARNERS:
        raise UserError(f"--learner: unknown learner {learner!r} (use {', '.join(LEARNERS)})")
    return Learch(n_steps=n, n_iter=10, random_state=seed, **LEARNERS[learner])


def demo_seed(seed: int, scenario_index: int, i: int) -> int:
    return int(np.random.SeedSequence((seed, scenario_index, i)).generate_state(1)[0])


def whole_demo(teacher: Teacher, scenarios: Sequence[Scenario], seed: int, i: int,
               ) -> Demonstration:
    """Whole demonstration ``i`` of the session (scenarios in turn, starts cycled by seed)."""
    k = i % len(scenarios)
    scenario, j = scenarios[k], i // len(scenarios)
    start = scenario.starts[(seed + j) % len(scenario.starts)]
    return teacher.demonstrate(scenario, start, demo_seed(seed, k, j), CREATED)


def evaluate_tests(policy, tests: Sequence[TestSet], max_ticks: int | None) -> dict:
    episodes = [rollout_policy(policy, t.scenario, s, max_ticks=max_ticks)
                for t in tests for s in t.starts]
    if not episodes:
        raise UserError("--test: no held-out episodes to evaluate")
    fields = {"success_rate": "success", "stuck_rate": "stuck"}
    return {m: float(np.mean([float(getattr(e, fields.get(m, m))) for e in episodes]))
            for m in METRICS}


def drive(policy, scenario: Scenario, start: Position, max_ticks: int | None,
          stop: Callable[[list[World]], tuple[int, str] | None]) -> tuple[list[World], tuple | None]:
    """The policy drives from ``start``; ``stop(worlds)`` after each tick returns the
    take-over ``(tick, reason)`` once there is one."""
    limit = scenario.horizon if max_ticks is None else min(scenario.horizon, max_ticks)
    worlds = [initial_world(scenario, start)]
    while not worlds[-1].done and worlds[-1].tick < limit:
        found = stop(worlds)
        if found is not None:
            return worlds, found
        worlds.append(step(worlds[-1], policy.act(worlds[-1])))
    return worlds, stop(worlds) if not worlds[-1].done else None


def seen_trouble(stall_ticks: int):
    """The ``corrections`` rule: the first trouble seen, stepped back to where it began."""
    def stop(worlds):
        found = [t for t in trouble(worlds, stall_ticks) if t.seen <= len(worlds) - 1]
        return None if not found else (found[0].tick, "chosen")
    return stop


def asked_for_help(policy, training):
    """The ``asked`` rule: the first tick the robot asks (:mod:`learch.teach.help`, its
    thresholds chosen on validation data; ``training``: the rows novelty is measured against)."""
    from learch.teach.help import HelpMonitor

    monitor = HelpMonitor(policy, training=training)
    state = {"reset": False}

    def stop(worlds):
        if not state["reset"]:
            monitor.reset(worlds[0])
            state["reset"] = True
        request = monitor.check(worlds[-1])
        return None if request is None else (worlds[-1].tick, f"asked:{request.reason}")
    return stop


def correction_record(scenario, start, worlds, tick, reason, teacher, ticks, policy, n):
    """What the page's Correct saves after a take-over at ``tick`` of ``worlds``."""
    taught = teacher.drive(worlds[tick], ticks)
    commands = [w.last_command for w in worlds[1:tick + 1]]
    commands += [w.last_command for w in taught[1:]]
    taken, current = len(taught) - 1, taught[-1]
    while len(commands) - tick < n and not current.done:  # the model extends to N commands
        command = policy.act(current)
        current = step(current, command)
        commands.append(command)
    return Demonstration(scenario=scenario, start=start, commands=tuple(commands),
                         source="correction", created=CREATED, instances_from=tick,
                         handback=tick + taken, takeover_reason=reason)


def fixed(policy, demo: Demonstration, max_ticks: int | None, stall_ticks: int) -> bool:
    """Replayed from its start, the retrained policy shows no trouble beginning between the
    take-over and the hand-back plus ``stall_ticks``."""
    episode = rollout_policy(policy, demo.scenario, demo.start, max_ticks=max_ticks)
    end = demo.handback + stall_ticks
    return not any(demo.instances_from <= t.tick < end
                   for t in trouble(episode.worlds(), stall_ticks))


def validation_score(policy, scenarios: Sequence[Scenario], max_ticks: int | None) -> tuple:
    """(successes, minus avoidable collisions) from the training starts: the roll-back check."""
    return validate_on(policy, scenarios, max_ticks).score()


def run_session(scenarios: Sequence[Scenario], tests: Sequence[TestSet], teacher: TeacherSpec,
                protocol: str, learner: str, seed: int, settings: TeachSettings,
                progress: Callable[[int], None] | None = None) -> SessionResult:
    """One session (module docstring); ``progress(ticks)`` after each round."""
    if protocol not in PROTOCOLS:
        raise UserError(f"--protocol: unknown protocol {protocol!r} (use {', '.join(PROTOCOLS)})")
    if not scenarios:
        raise UserError("--scenario: give at least one training scenario")
    session = _Session(scenarios, tests, Teacher(teacher, seed), protocol, learner, seed,
                       settings, progress or (lambda ticks: None))
    return session.run()


class _Session:
    def __init__(self, scenarios, tests, teacher, protocol, learner, seed, settings, progress):
        self.scenarios, self.tests, self.teacher = list(scenarios), list(tests), teacher
        self.protocol, self.learner, self.seed, self.s = protocol, learner, seed, settings
        self.progress = progress
        self.model = None
        self.ticks = 0
        self.rows: list[dict] = []
        self.corrections: list[dict] = []
        self.cursor = 0
        self.scores: dict[int, tuple] = {}
        self.demos: list = []
        self.budget = settings.budget

    def policy(self):
        return self.model  # the model acts with its own safety (LEARNERS)

    def run(self) -> SessionResult:
        if self.s.budget_demos is not None:
            self.budget = sum(whole_demo(self.teacher, self.scenarios, self.seed, i).teacher_ticks
                              for i in range(self.s.budget_demos * len(self.scenarios)))
        seeds = [whole_demo(self.teacher, self.scenarios, self.seed, i)
                 for i in range(self.s.seed_demos * len(self.scenarios))]
        self._retrain(seeds, None)
        self.ticks = sum(d.teacher_ticks for d in seeds)
        self._row()
        made = len(seeds)
        while self.ticks < self.budget and (self.s.max_rounds is None
                                            or len(self.rows) <= self.s.max_rounds):
            if self.protocol == "demos":
                demo = whole_demo(self.teacher, self.scenarios, self.seed, made)
                made += 1
                if self.ticks + demo.teacher_ticks > self.budget:
                    break
                self._retrain([demo], None)
                self.ticks += demo.teacher_ticks
                self._row()
            elif not self._correct():
                break
        return SessionResult(self.rows, self.corrections,
                             self._help_score() if self.protocol == "asked" else None)

    def _training(self):
        from learch.teach.help import training_features

        return training_features(self.model, self.demos)

    def _help_score(self) -> dict:
        from learch.teach.help import DEFAULT_THRESHOLDS
        from learch.teach.help_scores import score, traces

        training = self._training()
        found = score([t for test in self.tests for t in traces(
            self.policy(), test.scenario, test.starts, training, self.s.max_ticks)],
            DEFAULT_THRESHOLDS)
        return {"requests": found.requests, "true_requests": found.true_requests,
                "events": found.events, "caught": found.caught, "ticks": found.ticks}

    def _retrain(self, demos, goal):
        validate = None
        if self.s.corrections.rollback:
            def validate(model):
                key = (id(model), len(getattr(model, "history_", ())))  # trained in place
                if key not in self.scores:
                    self.scores[key] = validation_score(model, self.scenarios, self.s.max_ticks)
                return self.scores[key]
        done = retrain(self.model, demos, self.s.corrections, goal=goal, validate=validate,
                       make=lambda: make_model(self.learner, self.s.steps, self.seed))
        if not done.rolled_back:
            self.demos += list(demos)
        self.model = done.model
        return done

    def _row(self) -> dict:
        row = {"protocol": self.protocol, "learner": self.learner, "seed": self.seed,
               "round": len(self.rows), "teacher_ticks": self.ticks}
        row.update(evaluate_tests(self.policy(), self.tests, self.s.max_ticks))
        self.rows.append(row)
        self.progress(self.ticks)
        return row

    def _starts(self):
        pairs = [(s, st) for s in self.scenarios for st in s.starts]
        for _ in range(len(pairs)):
            self.cursor += 1
            yield pairs[(self.cursor - 1) % len(pairs)]

    def _correct(self) -> bool:
        """One correction round; ``False`` when no start needs one."""
        policy = self.policy()
        training = self._training() if self.protocol == "asked" else None
        for scenario, start in self._starts():
            rule = seen_trouble(self.s.stall_ticks) if self.protocol == "corrections" \
                else asked_for_help(policy, training)
            worlds, found = drive(policy, scenario, start, self.s.max_ticks, rule)
            if found is not None:
                break
        else:
            return False
        tick, reason = found
        ticks = min(self.s.takeover_ticks, self.budget - self.ticks)
        demo = correction_record(scenario, start, worlds, tick, reason, self.teacher, ticks,
                                 policy, self.s.steps)
        before = self.rows[-1]
        trouble = trouble_ahead(policy, worlds[:tick + 1])  # what the page's fix check looks for
        done = self._retrain([demo], correction_goal(demo, self.s.steps, None, trouble))
        self.ticks += demo.teacher_ticks
        row = self._row()
        self.corrections.append({
            "round": row["round"], "takeover": tick, "handback": demo.handback,
            "reason": reason, "teacher_ticks": demo.teacher_ticks,
            "fixed": fixed(self.policy(), demo, self.s.max_ticks, self.s.stall_ticks),
            "regressed": row["success_rate"] < before["success_rate"]
            or row["collisions"] > before["collisions"],
            "held": done.held, "rolled_back": done.rolled_back,
            "retrain_s": done.seconds, "iterations": done.iterations,
            "first_command": demo.commands[tick],
            "stops": sum(c == "stop" for c in demo.commands[tick:demo.handback]),
        })
        return True


def rates(corrections: Sequence[dict]) -> dict:
    """Fix and regression rates of corrections (NaN with none)."""
    count = len(corrections)
    return {"corrections": count,
            "fix_rate": sum(c["fixed"] for c in corrections) / count if count else math.nan,
            "regression_rate": (sum(c["regressed"] for c in corrections) / count
                                if count else math.nan)}


__all__ = ["COLUMNS", "LEARNERS", "METRICS", "PROTOCOLS", "SessionResult", "TeachSettings",
           "TestSet", "correction_record", "evaluate_tests", "fixed", "make_model", "rates",
           "run_session", "whole_demo"]
