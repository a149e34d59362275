"""The claims on the test behaviour, N = 5 against N = 1 (paper Figs. 8 and 11; docs/design.md §5).

Each function grades one claim from a :class:`learch.repro.records.BehaviourResult`: pooled
per-episode means over every test set, and on the claim's focus scenario (``smooth-turn`` for
smoothness, ``trap`` for trapping). Their analysis reads the failures of the highest N,
including why its last plans finish late (:class:`learch.repro.records.LateFinish`).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

from learch.repro.behaviour import NEAR_GOAL_RADIUS
from learch.repro.records import BehaviourResult, LateFinish
from learch.repro.verdicts import REPRODUCED, Claim, grade, mean


def _pooled(rows: Sequence[dict], policy: str, field: str, tests: Sequence[str] | None = None
            ) -> float:
    """The per-episode mean of ``field`` over the chosen test sets (weighted by episodes)."""
    if field == "turns_per_move":  # a frozen robot is not a smooth one
        moves = _pooled(rows, policy, "moves", tests)
        return _pooled(rows, policy, "direction_changes", tests) / max(moves, 1e-9)
    chosen = [r for r in rows if r["policy"] == policy and (tests is None or r["test"] in tests)]
    episodes = sum(r["episodes"] for r in chosen)
    return sum(r[field] * r["episodes"] for r in chosen) / max(episodes, 1)


@dataclasses.dataclass(frozen=True)
class _Comparison:
    """One figure of the lowest and the highest N, overall and on the claim's focus test."""

    rows: list[dict]
    low: str
    high: str
    field: str
    focus: str | None

    def value(self, policy: str, focused: bool = False) -> float:
        return _pooled(self.rows, policy, self.field, [self.focus] if focused else None)

    @property
    def checks(self) -> list[bool]:
        checks = [self.value(self.high) < self.value(self.low)]
        if self.focus:
            checks.append(self.value(self.high, True) < self.value(self.low, True))
        return checks

    def short(self, policy: str) -> str:
        return policy.removeprefix("LEARCH ")


def _compare(behaviour: BehaviourResult, steps: Sequence[int], field: str,
             focus: str | None) -> _Comparison:
    return _Comparison(behaviour.rows, f"LEARCH N={min(steps)}", f"LEARCH N={max(steps)}",
                       field, focus)


def _behaviour_claim(key: str, figure: str, what: str, unit: str, c: _Comparison,
                     analysis: str) -> Claim:
    lo, hi, demo = c.value(c.low), c.value(c.high), c.value("demonstrator")
    sentence = (f"over all test episodes {unit} is {hi:.3f} at {c.short(c.high)} vs {lo:.3f} at "
                f"{c.short(c.low)} (demonstrator {demo:.3f})")
    if c.focus:
        sentence += f"; on {c.focus} {c.value(c.high, True):.3f} vs {c.value(c.low, True):.3f}"
    success = (f"; success rate {_pooled(c.rows, c.high, 'success_rate'):.2f} at "
               f"{c.short(c.high)} vs {_pooled(c.rows, c.low, 'success_rate'):.2f} at "
               f"{c.short(c.low)}")
    verdict = grade(*c.checks)
    return Claim(key, figure, f"N = 5 {what} than N = 1", verdict, sentence + success + ".",
                 analysis if verdict != REPRODUCED else "")


def _failures(behaviour: BehaviourResult, c: _Comparison) -> str:
    """How the highest N fails its test episodes, and why its last plans finish late."""
    mine = [r for r in behaviour.rows if r["policy"] == c.high]
    total = sum(r["episodes"] for r in mine)
    failed = round(sum(r["episodes"] * (1 - r["success_rate"]) for r in mine))
    name = c.short(c.high)
    if failed == 0:
        return f"{name} succeeds in every test episode."
    near = sum(r["failed_near_goal"] for r in mine)
    text = f"{name} fails {failed} of {total} test episodes" + (
        f", {near} of them ending within {NEAR_GOAL_RADIUS} cells of the last waypoint with only "
        "that waypoint left." if near else ".")
    late = [f for f in behaviour.late_finishes if f.policy == c.high]
    if late:
        text += " " + _late_finishes(late, behaviour.done_log_costs.get(c.high, ()))
    return text


def _late_finishes(late: Sequence[LateFinish], done: Sequence[float]) -> str:
    """Why the final plans finish late: their log-cost gap, split at the finish."""
    gap = mean([f.earliest_log_cost - f.chosen_log_cost for f in late])
    text = (f"In {len(late)} of these its final plan reaches the waypoint later than another "
            f"candidate could; the cheapest candidate finishing earliest costs {gap:.2f} more "
            "in log-cost on average")
    if len(done) < 2:
        return text + "."

    def finished(step: int | None) -> float:  # the steps after finishing at ``step``
        return 0.0 if step is None else sum(done[step:])

    share = mean([finished(f.earliest_finish) - finished(f.chosen_finish) for f in late])
    return (text + f", {share:+.2f} of it from the steps after its finish and "
            f"{gap - share:+.2f} from the steps up to it. After the last waypoint every step "
            "carries one constant feature vector (docs/design.md §3), which the model scores "
            f"{', '.join(f'{v:+.2f}' for v in done[1:])} at steps 2-{len(done)}, so "
            + ("the finished steps make finishing early dearer." if share > 0 else
               "the finished steps do not make finishing early dearer; the steps before the "
               "finish do."))


def _relation(a: float, b: float) -> str:
    return "more" if a > b else "less" if a < b else "as much"


def turns_less(behaviour: BehaviourResult, steps: Sequence[int]) -> Claim:
    """Fig. 8: N = 5 changes direction less (per move) than N = 1."""
    c = _compare(behaviour, steps, "turns_per_move", "smooth-turn")
    lo, hi, demo = c.value(c.low), c.value(c.high), c.value("demonstrator")
    flo, fhi = c.value(c.low, True), c.value(c.high, True)
    fdemo = c.value("demonstrator", True)
    analysis = (
        f"{_failures(behaviour, c)} Against the demonstrator's {demo:.3f} direction changes "
        f"per move overall, {c.short(c.low)} has {lo - demo:+.3f} and {c.short(c.high)} "
        f"{hi - demo:+.3f} ({flo - fdemo:+.3f} and {fhi - fdemo:+.3f} on {c.focus}, against "
        f"its {fdemo:.3f}): {c.short(c.low)}'s excess over the demonstrations is what a longer "
        "horizon would have to remove (paper 4.2, Fig. 8: up-right-up at N = 1, up-up-right "
        f"at N = 5), and {c.short(c.high)} turns {_relation(hi, lo)} than {c.short(c.low)} "
        f"overall and {_relation(fhi, flo)} on {c.focus}."
    )
    return _behaviour_claim("turns-less", "Fig. 8", "changes direction less",
                            "direction changes per move", c, analysis)


def trapped_less(behaviour: BehaviourResult, steps: Sequence[int]) -> Claim:
    """Fig. 11: N = 5 gets trapped (stuck) less than N = 1."""
    c = _compare(behaviour, steps, "stuck_rate", "trap")
    flo, fhi = c.value(c.low, True), c.value(c.high, True)
    analysis = _failures(behaviour, c)
    if not fhi < flo and flo == 0:
        clo = _pooled(c.rows, c.low, "collisions", [c.focus])
        chi = _pooled(c.rows, c.high, "collisions", [c.focus])
        slo = _pooled(c.rows, c.low, "success_rate", [c.focus])
        shi = _pooled(c.rows, c.high, "success_rate", [c.focus])
        analysis += (f" On {c.focus} {c.short(c.low)} is not trapped either ({flo:.3f} vs "
                     f"{fhi:.3f})")
        if min(clo, chi) > 0 and min(slo, shi) == 1:
            analysis += (f": with {clo:.1f} and {chi:.1f} collisions per episode, both collide "
                         "on the way and still reach the waypoint in every episode (the paper's "
                         "N = 5 behaviour of Fig. 11) instead of freezing, so there is no "
                         "freezing for N = 5 to avoid.")
        else:
            analysis += "."
    elif not fhi < flo:
        analysis += (f" On {c.focus} {c.short(c.high)} is stuck in {fhi:.0%} of the episodes, "
                     f"{c.short(c.low)} in {flo:.0%}.")
    return _behaviour_claim("trapped-less", "Fig. 11", "gets trapped less",
                            "the share of stuck episodes", c, analysis)


def collides_less(behaviour: BehaviourResult, steps: Sequence[int]) -> Claim:
    """Figs. 8 and 11: N = 5 collides less than N = 1 over all test episodes."""
    c = _compare(behaviour, steps, "collisions", None)
    tests = list(dict.fromkeys(r["test"] for r in c.rows if r["policy"] == c.high))
    more = [t for t in tests if _pooled(c.rows, c.high, "collisions", [t])
            > _pooled(c.rows, c.low, "collisions", [t])]
    analysis = (_failures(behaviour, c)
                + f" {c.short(c.high)} collides more than {c.short(c.low)} on {len(more)} of "
                f"{len(tests)} test sets" + (f" ({', '.join(more)})." if more else "."))
    return _behaviour_claim("collides-less", "Figs. 8, 11", "collides less",
                            "collisions per episode", c, analysis)
