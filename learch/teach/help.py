"""The robot asks for help (docs/design.md §8, "Help signal"; issue 16, item 3).

A :class:`HelpMonitor` watches a policy as it acts. Called with each world *before* the policy
acts on it, :meth:`HelpMonitor.check` returns a :class:`HelpRequest` (the tick, a reason, a line
of page text) or ``None``. The reasons, in the order they are tried (:data:`HELP_REASONS`):

* ``no-safe-plan``: every candidate sequence of the acting model's plan has a predicted
  collision (the shield has nothing collision-free to offer).
* ``predicted-collision``: the chosen sequence has more predicted collisions than the fewest
  any candidate has: a collision the policy could avoid and is about to plan into (never
  under the shield, which picks among the fewest).
* ``stall``: no progress for ``stall_ticks`` ticks up to this world, progress as the adaptive
  policy counts it (:meth:`learch.learn.adaptive.AdaptivePolicy.observe`: a new waypoint, or
  a cell not visited since the active waypoint became active).
* ``small-margin``: the best first command's plan and the second-best first command's plan
  differ in log-cost (``S``, :mod:`learch.learn.search`) by less than ``margin``, among the
  candidates the policy may choose (under the shield: the fewest-collision ones). One valid
  first command leaves nothing to choose: no margin.
* ``novel``: the step the policy is about to take is unlike every demonstrated step it learned
  from: the root-mean-square distance of its step features phi (the first command of the
  chosen plan, :class:`learch.learn.features.Featurizer`) to the nearest row of ``training``
  (:func:`training_features`) exceeds ``novelty``.

A reason *asks once when it starts to fire*: while it keeps firing at the following ticks it
does not ask again (a person who answered ``Go on`` is not asked the same thing every tick);
``repeat=True`` asks at every tick it fires. A world that does not follow the previous one
(tick 0, a tick that is not the previous + 1, another scenario) starts a new episode, as
:meth:`reset` does.

The policies: a :class:`learch.learn.learner.Learch` model at any N (its own ``safety``), an
object with ``plan(world)`` (the app's shielded model and adaptive policy), and
:class:`learch.learn.adaptive.AdaptivePolicy` (the plan of the model that acts next, a
commitment of its ``progress`` escape counted as the commands it will carry out). A policy
that does not plan (the baseline, the demonstrator) can only ask for a stall.

Thresholds (:data:`DEFAULT_THRESHOLDS`) are chosen on validation starts of training worlds
(:mod:`learch.teach.help_scores`; the table is in ``docs/results``); never on held-out tests.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable, Sequence

import numpy as np

from learch.core.world import World, rollout
from learch.learn.adaptive import AdaptivePolicy
from learch.learn.features import Featurizer

HELP_REASONS = ("no-safe-plan", "predicted-collision", "stall", "small-margin", "novel")
"""Why the robot asks, in the order the reasons are tried (module docstring)."""


@dataclasses.dataclass(frozen=True)
class HelpRequest:
    """The robot asks for help at ``tick`` for ``reason`` (one of :data:`HELP_REASONS`)."""

    tick: int
    reason: str
    detail: str
    """One line for the page, e.g. ``no collision-free move: take over?``."""


@dataclasses.dataclass(frozen=True)
class HelpThresholds:
    """When the graded reasons fire (module docstring)."""

    margin: float
    """``small-margin`` fires when the best two first commands differ by less (log-cost)."""
    novelty: float
    """``novel`` fires when the distance to the nearest training step exceeds it."""
    stall_ticks: int
    """``stall`` fires after this many ticks without progress."""


DEFAULT_THRESHOLDS = HelpThresholds(margin=0.0, novelty=math.inf, stall_ticks=8)
"""Chosen on validation starts and validation waypoints of the training worlds of the traps and
corridors families (``python -m learch.repro.help_signal``; the candidates' table is
``docs/results/help_signal.md``): among the 252 candidates with at most one false request per
50 ticks, the highest recall, then the fewest false requests. ``small-margin`` and ``novel``
are off: the 12 best candidates all have ``small-margin`` off, and a novelty threshold tied
with none (it asked nowhere the others did not)."""


@dataclasses.dataclass(frozen=True)
class HelpSignals:
    """What the monitor measured at one world, before any threshold."""

    tick: int
    planned: bool
    """The policy planned (the plan-based reasons can fire)."""
    safe_plans: int = 0
    """Candidates with no predicted collision."""
    chosen_collisions: int = 0
    """Predicted collisions of the sequence the policy will carry out."""
    fewest_collisions: int = 0
    """The fewest predicted collisions of any candidate."""
    stall: int = 0
    """Ticks without progress up to this world."""
    margin: float = math.inf
    """Log-cost of the second-best first command's best allowed plan minus the best's."""
    choices: tuple[str, ...] = ()
    """The best and the second-best first command."""
    novelty: float = 0.0
    """Distance of the chosen step's features to the nearest training step (0 with none)."""
    done: bool = False


def fired(signals: HelpSignals, thresholds: HelpThresholds) -> tuple[str, ...]:
    """The reasons that fire at ``signals``, in :data:`HELP_REASONS` order."""
    if signals.done:
        return ()
    out = []
    if signals.planned and signals.safe_plans == 0:
        out.append("no-safe-plan")
    if signals.planned and signals.chosen_collisions > signals.fewest_collisions:
        out.append("predicted-collision")
    if signals.stall >= thresholds.stall_ticks:
        out.append("stall")
    if signals.planned and signals.margin < thresholds.margin:
        out.append("small-margin")
    if signals.novelty > thresholds.novelty:
        out.append("novel")
    return tuple(out)


def detail(reason: str, signals: HelpSignals) -> str:
    """The page's line for ``reason`` at ``signals``."""
    if reason == "no-safe-plan":
        return "no collision-free move: take over?"
    if reason == "predicted-collision":
        return "my plan runs into an agent that I could avoid: take over?"
    if reason == "stall":
        return f"no progress for {signals.stall} ticks: take over?"
    if reason == "small-margin":
        first, second = (signals.choices + ("?", "?"))[:2]
        return f"{first} and {second} look almost as good: take over?"
    if reason == "novel":
        return "this looks unlike anything I was shown: take over?"
    raise ValueError(f"unknown help reason {reason!r} (choose from {', '.join(HELP_REASONS)})")


def next_request(previous: Sequence[str], signals: HelpSignals, thresholds: HelpThresholds,
                 repeat: bool = False) -> tuple[tuple[str, ...], HelpRequest | None]:
    """``(reasons firing now, the request)``: the first reason firing now that did not fire at
    the previous tick (``previous``), or with ``repeat`` the first firing now."""
    now = fired(signals, thresholds)
    new = [r for r in now if repeat or r not in previous]
    if not new:
        return now, None
    return now, HelpRequest(signals.tick, new[0], detail(new[0], signals))


# --------------------------------------------------------------------------------------------
# What the policy will do


def _models(policy) -> list:
    if isinstance(policy, AdaptivePolicy):
        return [policy.models[n] for n in sorted(policy.models)]
    return [getattr(policy, "model", policy)]


def _acting_plan(policy, world: World):
    """``(plan, commands carried out)`` of what acts at ``world``, or ``(None, ())``."""
    plan_of = getattr(policy, "plan", None)
    if plan_of is not None:
        plan = plan_of(world)
        return plan, tuple(plan.commands)
    if isinstance(policy, AdaptivePolicy):
        n, committed = policy.preview(world)
        model = policy.models[n]
        safety = policy.safety if policy.safety is not None else getattr(model, "safety", "off")
        plan = model.plan(world, safety=safety)
        return plan, committed or tuple(plan.commands)
    return None, ()


def _margin(plan) -> tuple[float, tuple[str, ...]]:
    """The log-cost margin between the best two first commands the policy may choose."""
    rows = range(len(plan.candidates))
    if plan.safety == "shield" and plan.collisions:
        fewest = min(plan.collisions)
        rows = [i for i in rows if plan.collisions[i] == fewest]
    best: dict[str, float] = {}
    for i in rows:
        commands, cost = plan.candidates[i]
        log_cost = math.log(cost) if cost > 0 else -math.inf
        if commands[0] not in best or log_cost < best[commands[0]]:
            best[commands[0]] = log_cost
    if len(best) < 2:
        return math.inf, tuple(best)
    ranked = sorted(best.items(), key=lambda item: item[1])
    return ranked[1][1] - ranked[0][1], (ranked[0][0], ranked[1][0])


def training_features(model, demonstrations: Iterable) -> np.ndarray:
    """float32 (M, d): phi of every demonstrated step (the teacher's stretch of a correction)
    of ``demonstrations``, with ``model``'s feature set: the rows novelty is measured against."""
    rows = []
    featurizers: dict = {}
    for demo in demonstrations:
        key = id(demo.scenario)
        if key not in featurizers:
            featurizers[key] = Featurizer(demo.scenario, model.feature_set_)
        featurizer = featurizers[key]
        worlds = demo.worlds()
        end = len(demo.commands) if getattr(demo, "handback", None) is None else demo.handback
        for t in range(demo.instances_from, end):
            if worlds[t].done:
                break
            rows.append(featurizer.phi(worlds[t], demo.commands[t], worlds[t + 1]))
    if not rows:
        return np.zeros((0, 0), dtype=np.float32)
    return np.stack(rows).astype(np.float32)


# --------------------------------------------------------------------------------------------
# The monitor


class HelpMonitor:
    """Asks for help for ``policy`` (module docstring); call :meth:`check` before each act."""

    def __init__(self, policy, thresholds: HelpThresholds = DEFAULT_THRESHOLDS,
                 training: np.ndarray | None = None, repeat: bool = False):
        self.policy = policy
        self.thresholds = thresholds
        self.training = None if training is None or len(training) == 0 else np.asarray(
            training, dtype=np.float32)
        self.repeat = repeat
        self._featurizers: dict = {}
        self.reset(None)

    def reset(self, world: World | None) -> None:
        """Start a new episode at ``world`` (after a hand-back, say): no stall, nothing asked."""
        self._progress = AdaptivePolicy({1: None}, low=1, high=1)
        self._previous: tuple[str, ...] = ()
        if world is not None:
            self._progress.observe(world)
            self._last = world
        else:
            self._last = None

    def _stall(self, world: World) -> int:
        if self._last is world:
            return self._progress.stall
        self._last = world
        return self._progress.observe(world)

    def signals(self, world: World) -> HelpSignals:
        """Measure ``world`` (recording it in the episode's progress)."""
        stall = self._stall(world)
        if world.done:
            return HelpSignals(world.tick, planned=False, stall=stall, done=True)
        plan, carried = _acting_plan(self.policy, world)
        if plan is None:
            return HelpSignals(world.tick, planned=False, stall=stall)
        collisions = plan.collisions or (0,) * len(plan.candidates)
        if carried == tuple(plan.candidates[plan.chosen][0]):
            chosen = collisions[plan.chosen]
        else:  # a commitment of the adaptive policy's escape
            chosen = rollout(world, carried)[-1].collisions - world.collisions
        margin, choices = _margin(plan)
        return HelpSignals(
            tick=world.tick, planned=True, safe_plans=sum(1 for c in collisions if c == 0),
            chosen_collisions=int(chosen), fewest_collisions=int(min(collisions)), stall=stall,
            margin=margin, choices=choices, novelty=self._novelty(world, carried[0]))

    def _novelty(self, world: World, command: str) -> float:
        if self.training is None:
            return 0.0
        key = id(world.scenario)
        if key not in self._featurizers:
            model = _models(self.policy)[-1]
            self._featurizers = {key: Featurizer(world.scenario, model.feature_set_)}
        featurizer = self._featurizers[key]
        after = rollout(world, (command,))[-1]
        phi = featurizer.phi(world, command, after)
        if phi.shape[0] != self.training.shape[1]:
            raise ValueError(f"training features have {self.training.shape[1]} columns, the "
                             f"policy's steps {phi.shape[0]}")
        distances = np.sqrt(np.mean((self.training - phi) ** 2, axis=1))
        return float(distances.min())

    def check(self, world: World) -> HelpRequest | None:
        """The request at ``world`` (before the policy acts on it), or ``None``."""
        signals = self.signals(world)
        self._previous, request = next_request(self._previous, signals, self.thresholds,
                                               self.repeat)
        return request


__all__ = ["DEFAULT_THRESHOLDS", "HELP_REASONS", "HelpMonitor", "HelpRequest", "HelpSignals",
           "HelpThresholds", "detail", "fired", "next_request", "training_features"]
