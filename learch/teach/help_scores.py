"""How good the help signal is: precision and recall against actual trouble, false requests per
50 ticks, and the thresholds chosen on validation data (docs/design.md §8; issue 16, item 3).

* **Trouble** at a tick (docs/design.md §8): an avoidable collision of the command taken there
  (:func:`learch.core.world.avoidable_at`), or a stall: a tick at which the robot has made no
  progress for :data:`STUCK_TICKS` ticks (the evaluation's "stuck",
  :mod:`learch.evaluation.episodes`). An *event* is an avoidable collision, or the tick a stall
  reaches :data:`STUCK_TICKS` (one event per stall however long it lasts).
* A **request** is what :class:`learch.teach.help.HelpMonitor` returns (a reason asks once,
  when it starts to fire). It is *true* when trouble comes within the next
  :data:`TROUBLE_HORIZON` ticks (at its own tick or up to ``M`` later), *false* otherwise.
* **Precision**: true requests / requests. **Recall**: events with a request at most ``M``
  ticks before them (or at their tick) / events. **False requests per 50 ticks**: false
  requests / ticks driven * 50.

:func:`trace` rolls a policy out once and keeps the monitor's measurements of every tick, so
every candidate threshold is scored on the same episodes without rolling out again
(:func:`score`). :func:`choose_thresholds` picks, among candidates with at most
:data:`MAX_FALSE_PER_50` false requests per 50 ticks on *validation* traces, the one with the
highest recall (then the fewest false requests, then the first in the grid); held-out traces
only report (:func:`markdown`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Iterable, Mapping, Sequence

from learch.core.world import avoidable_at, initial_world, step
from learch.evaluation.episodes import DEFAULT_STUCK_TICKS
from learch.teach.help import HELP_REASONS, HelpMonitor, HelpSignals, HelpThresholds, next_request

TROUBLE_HORIZON = 5
"""M: a request is true when trouble comes within this many ticks."""
STUCK_TICKS = DEFAULT_STUCK_TICKS
"""Ticks without progress that make a stall trouble (the evaluation's ``stuck``)."""
MAX_FALSE_PER_50 = 1.0
"""The target's bound on false requests per 50 ticks."""
TARGET_RECALL = 0.8
MARGINS = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2)
NOVELTIES = (math.inf, 0.6, 0.45, 0.35, 0.3, 0.25)
STALL_TICKS = (10 ** 6, 8, 6, 5, 4, 3, 2)
"""The candidate grid (``margin`` 0, ``novelty`` inf and ``stall_ticks`` 10**6 switch a
reason off)."""


@dataclasses.dataclass(frozen=True)
class Trace:
    """One episode of one policy: the monitor's measurements before each command, and trouble."""

    label: str
    signals: tuple[HelpSignals, ...]
    trouble: frozenset[int]
    """Ticks with trouble (module docstring)."""
    events: tuple[int, ...]
    """Ticks of trouble events: avoidable collisions and stalls reaching ``STUCK_TICKS``."""

    @property
    def ticks(self) -> int:
        return len(self.signals)


def trouble_events(worlds: Sequence) -> tuple[list[tuple[int, str]], frozenset[int]]:
    """``([(tick, kind)], trouble ticks)`` of one episode's consecutive ``worlds``: events of
    kind ``collision`` (an avoidable collision of the command at ``tick``) and ``stall`` (the
    tick a stall reaches :data:`STUCK_TICKS`), and every tick with trouble."""
    trouble, events = set(), []
    visited, stall = {worlds[0].robot}, 0
    for t, (before, after) in enumerate(zip(worlds, worlds[1:])):
        if avoidable_at(before, after) > 0:
            trouble.add(t)
            events.append((t, "collision"))
        if after.waypoint_index > before.waypoint_index:
            visited, stall = {after.robot}, 0
        elif after.robot not in visited:
            visited.add(after.robot)
            stall = 0
        else:
            stall += 1
        if stall >= STUCK_TICKS:
            trouble.add(t + 1)
            if stall == STUCK_TICKS:
                events.append((t + 1, "stall"))
    return sorted(events), frozenset(trouble)


def trouble_of(worlds: Sequence) -> tuple[frozenset[int], tuple[int, ...]]:
    """``(trouble ticks, event ticks)`` of one episode's consecutive ``worlds``."""
    events, trouble = trouble_events(worlds)
    return trouble, tuple(sorted({tick for tick, _ in events}))


def trace(policy, scenario, start=None, training=None, max_ticks: int | None = None,
          label: str = "") -> Trace:
    """Roll ``policy`` out from ``start`` (as :func:`learch.evaluation.rollout_policy` does),
    measuring every world with a :class:`HelpMonitor` before the policy acts on it."""
    monitor = HelpMonitor(policy, training=training)
    limit = scenario.horizon if max_ticks is None else int(max_ticks)
    world = initial_world(scenario, start)
    worlds, signals = [world], []
    while not world.done and world.tick < limit:
        signals.append(monitor.signals(world))
        world = step(world, policy.act(world))
        worlds.append(world)
    trouble, events = trouble_of(worlds)
    return Trace(label, tuple(signals), trouble, events)


def traces(policy, scenario, starts, training=None, max_ticks: int | None = None,
           label: str = "") -> list[Trace]:
    """:func:`trace` from each of ``starts``."""
    return [trace(policy, scenario, start, training, max_ticks, label) for start in starts]


def request_ticks(one: Trace, thresholds: HelpThresholds) -> list[tuple[int, str]]:
    """``(tick, reason)`` of every request the monitor makes over ``one`` with ``thresholds``."""
    previous: tuple[str, ...] = ()
    out = []
    for signals in one.signals:
        previous, request = next_request(previous, signals, thresholds)
        if request is not None:
            out.append((request.tick, request.reason))
    return out


@dataclasses.dataclass(frozen=True)
class Score:
    requests: int
    true_requests: int
    events: int
    caught: int
    ticks: int
    by_reason: tuple[tuple[str, int, int], ...] = ()
    """``(reason, requests, true requests)`` per reason."""

    @property
    def precision(self) -> float:
        return self.true_requests / self.requests if self.requests else math.nan

    @property
    def recall(self) -> float:
        return self.caught / self.events if self.events else math.nan

    @property
    def false_per_50(self) -> float:
        return 50.0 * (self.requests - self.true_requests) / self.ticks if self.ticks else math.nan

    @property
    def met(self) -> bool:
        return self.recall >= TARGET_RECALL and self.false_per_50 <= MAX_FALSE_PER_50


def score(traces: Iterable[Trace], thresholds: HelpThresholds,
          horizon: int = TROUBLE_HORIZON) -> Score:
    """Precision, recall and false requests of ``thresholds`` over ``traces`` (module docstring)."""
    requests = true = events = caught = ticks = 0
    per = {r: [0, 0] for r in HELP_REASONS}
    for one in traces:
        asked = request_ticks(one, thresholds)
        ticks += one.ticks
        for tick, reason in asked:
            good = any(t in one.trouble for t in range(tick, tick + horizon + 1))
            requests += 1
            true += good
            per[reason][0] += 1
            per[reason][1] += good
        times = [tick for tick, _ in asked]
        events += len(one.events)
        caught += sum(any(e - horizon <= t <= e for t in times) for e in one.events)
    return Score(requests, true, events, caught, ticks,
                 tuple((r, n, k) for r, (n, k) in per.items()))


def candidates(margins: Sequence[float] = MARGINS, novelties: Sequence[float] = NOVELTIES,
               stall_ticks: Sequence[int] = STALL_TICKS) -> list[HelpThresholds]:
    return [HelpThresholds(m, v, s) for m, v, s in itertools.product(margins, novelties,
                                                                       stall_ticks)]


def choose_thresholds(traces: Sequence[Trace], grid: Sequence[HelpThresholds] | None = None
                      ) -> tuple[HelpThresholds, list[tuple[HelpThresholds, Score]]]:
    """The chosen thresholds (module docstring) and every candidate's score, best first."""
    grid = candidates() if grid is None else list(grid)
    scored = [(t, score(traces, t)) for t in grid]

    def rank(item):
        i, (_, s) = item
        allowed = s.false_per_50 <= MAX_FALSE_PER_50
        recall = -1.0 if math.isnan(s.recall) else s.recall
        return (not allowed, -recall, s.false_per_50, i)

    ordered = [pair for _, pair in sorted(enumerate(scored), key=rank)]
    return ordered[0][0], ordered


# --------------------------------------------------------------------------------------------
# Tables


def _number(value: float) -> str:
    if isinstance(value, float) and math.isinf(value):
        return "off"
    return f"{value:g}"


def thresholds_cell(t: HelpThresholds) -> str:
    stall = "off" if t.stall_ticks >= 10 ** 6 else str(t.stall_ticks)
    return f"margin {_number(t.margin) if t.margin else 'off'}, novelty {_number(t.novelty)}, stall {stall}"


def score_cells(s: Score) -> list[str]:
    return [str(s.requests), f"{s.precision:.2f}", f"{s.caught}/{s.events}", f"{s.recall:.2f}",
            f"{s.false_per_50:.2f}"]


CANDIDATE_COLUMNS = ("rank", "margin", "novelty", "stall_ticks", "allowed", "requests",
                     "true_requests", "precision", "events", "caught", "recall", "ticks",
                     "false_per_50")
"""help_signal_candidates.csv, in this order: every candidate scored on validation, best first
(``margin`` 0 and ``novelty``/``stall_ticks`` ``off`` are the reasons switched off; ``allowed``:
at most :data:`MAX_FALSE_PER_50` false requests per 50 ticks)."""


def candidates_csv(ranked: Sequence[tuple[HelpThresholds, Score]]) -> str:
    """Every candidate of :func:`choose_thresholds`, in its order (:data:`CANDIDATE_COLUMNS`)."""
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CANDIDATE_COLUMNS)
    for rank, (t, s) in enumerate(ranked, start=1):
        stall = "off" if t.stall_ticks >= 10 ** 6 else t.stall_ticks
        writer.writerow([rank, f"{t.margin:g}", _number(t.novelty), stall,
                         int(s.false_per_50 <= MAX_FALSE_PER_50), s.requests, s.true_requests,
                         f"{s.precision:.4f}", s.events, s.caught, f"{s.recall:.4f}", s.ticks,
                         f"{s.false_per_50:.4f}"])
    return buffer.getvalue()


def markdown(chosen: HelpThresholds, ranked: Sequence[tuple[HelpThresholds, Score]],
             heldout: Mapping[str, Sequence[Trace]], top: int = 12,
             csv_name: str | None = None) -> str:
    """The candidates' table (validation) and the chosen thresholds' held-out scores per policy
    (``heldout``: label -> traces) and pooled, with the target met or missed."""
    head = "| {} |\n| {} |".format
    cols = ["requests", "precision", "caught/events", "recall", "false per 50 ticks"]
    every = f"; all {len(ranked)} in [{csv_name}]({csv_name})" if csv_name else ""
    lines = [f"Validation candidates (the {top} best of {len(ranked)}{every}; chosen: "
             f"{thresholds_cell(chosen)}):", "",
             head(" | ".join(["thresholds"] + cols), " | ".join(["---"] * (len(cols) + 1)))]
    for t, s in ranked[:top]:
        lines.append("| " + " | ".join([thresholds_cell(t)] + score_cells(s)) + " |")
    lines += ["", f"Held-out tests, chosen thresholds (M = {TROUBLE_HORIZON} ticks; target: "
              f"recall >= {TARGET_RECALL} with at most {MAX_FALSE_PER_50:g} false request "
              "per 50 ticks):", "",
              head(" | ".join(["policy"] + cols + ["target"]),
                   " | ".join(["---"] * (len(cols) + 2)))]
    pooled: list[Trace] = []
    for label, traces in heldout.items():
        pooled += traces
        s = score(traces, chosen)
        lines.append("| " + " | ".join([label] + score_cells(s) + ["met" if s.met else "missed"])
                     + " |")
    s = score(pooled, chosen)
    lines.append("| " + " | ".join(["all"] + score_cells(s) + ["met" if s.met else "missed"])
                 + " |")
    lines += ["", "Held-out requests per reason (requests, true):", "",
              "| reason | requests | true |", "| --- | --- | --- |"]
    lines += [f"| {r} | {n} | {k} |" for r, n, k in s.by_reason]
    return "\n".join(lines) + "\n"


__all__ = ["CANDIDATE_COLUMNS", "MAX_FALSE_PER_50", "candidates_csv", "STUCK_TICKS", "Score", "TARGET_RECALL", "TROUBLE_HORIZON",
           "Trace", "candidates", "traces", "choose_thresholds", "markdown", "request_ticks", "score",
           "trace", "trouble_events", "trouble_of"]
