"""The paper's claims, one function each, graded from the numbers of a run (docs/design.md §5).

A claim function takes the records of its experiment (:mod:`learch.repro.records`) and returns
a :class:`learch.repro.verdicts.Claim`: a verdict from fixed checks, one evidence sentence with
the numbers, and, when the claim is not (fully) reproduced, an analysis in which every fact is
computed from the same records or is true of the code. This module holds the claims of the
training experiments (Figs. 1-5, 7, 10), :mod:`learch.repro.behaviour_claims` those of the
test behaviour (Figs. 8, 11); :func:`claims` grades a whole run.
"""

from __future__ import annotations

import math
from typing import Sequence

from learch.repro.behaviour_claims import collides_less, trapped_less, turns_less
from learch.repro.records import Curves, GatewayResult, Results, SimpleResult
from learch.repro.settings import FEATURE_SETS_FIG7, HUMAN_NOISE, NOISE_LEVELS, SIMPLE_SETTINGS
from learch.repro.verdicts import (
    NOT_REPRODUCED, PARTLY, REPRODUCED, VERDICTS, Claim, count, grade, mean, sentence,
)

NEAR_CHANCE = 0.4
"""Fig. 1: the classifier's training error counts as near chance from here (the paper's
refinement threshold, 3.1)."""
AGREEMENT = 0.8
"""Figs. 4-5: the share of the demonstrator's ticks on which the policy must agree with it."""
SIMILAR_RANGE = 0.05
"""Fig. 10's "similar" final training errors: within this absolute range of each other."""
TAIL = 10
"""The last iterations of a training curve that an analysis summarises."""
PAPER_REFINEMENT = (10, 1, 142)
"""Paper 3.3: mismatches without loss, original LEARCH vs refinement, of this many instances."""


def claims(results: Results) -> list[Claim]:
    """One :class:`Claim` per paper claim, graded from the numbers of ``results``."""
    steps = results.sizes.steps
    return [
        why_refinement(results.fig1),
        refinement(results.simple),
        perception_only_stuck(results.simple),
        *(gateway(g) for g in results.gateways),
        goal_features(results.fig7),
        steps_similar(results.fig10),
        turns_less(results.behaviour, steps),
        trapped_less(results.behaviour, steps),
        collides_less(results.behaviour, steps),
    ]


# --------------------------------------------------------------------------------------------
# Helpers


def _final(rows: list[dict], field: str) -> float:
    return float(rows[-1][field])


def _tail(rows: list[dict], field: str) -> list[float]:
    return [float(r[field]) for r in rows[-TAIL:]]


def _tail_summary(runs: dict[str, list[dict]], labels: Sequence[str], field: str,
                  ranges: bool = False) -> str:
    """'over the last k iterations the means are a x, b y' (with ranges: 'a x (lo-hi)')."""
    tails = {k: _tail(runs[k], field) for k in labels}
    k = min(len(t) for t in tails.values())
    cells = [f"{label} {mean(t):.3f}" + (f" ({min(t):.3f}-{max(t):.3f})" if ranges else "")
             for label, t in tails.items()]
    return (f"over the last {k} iterations the means {'and ranges ' if ranges else ''}are "
            + ", ".join(cells))


def _settled(history: list[dict], field: str) -> int:
    """The iteration from which ``field`` keeps its final value."""
    final = history[-1][field]
    iteration = history[-1]["iteration"]
    for row in reversed(history):
        if row[field] != final:
            break
        iteration = row["iteration"]
    return int(iteration)


# --------------------------------------------------------------------------------------------
# Figs. 1-3


def why_refinement(fig1: Curves) -> Claim:
    """Fig. 1: the classifier's error climbs towards chance while the error with loss falls."""
    rows = fig1.runs["original LEARCH"]
    first_loss, last_loss = float(rows[0]["error_with_loss"]), _final(rows, "error_with_loss")
    updates = [float(r["classifier_error"]) for r in rows
               if not math.isnan(float(r["classifier_error"]))]
    peak = max(updates, default=math.nan)
    falls, near_chance = last_loss <= first_loss, peak >= NEAR_CHANCE
    verdict = grade(falls, near_chance)
    notes = []
    if not falls:
        notes.append(f"the error with loss ends above where it starts ({first_loss:.3f} to "
                     f"{last_loss:.3f})")
    if not updates:
        notes.append("no iteration added a round to the model, so there is no classifier error")
    elif not near_chance:
        notes.append(f"the classifier's training error stays below {NEAR_CHANCE} in all "
                     f"{len(updates)} iterations that added a round")
    return Claim(
        "why-refinement", "Fig. 1",
        "as the learned policy approaches the demonstrations its error with loss falls while "
        "the classifier's training error rises towards chance, so the data set needs refinement",
        verdict,
        f"on simple-dynamic the error with loss goes from {first_loss:.3f} to {last_loss:.3f} "
        f"while the classifier's training error peaks at {peak:.3f} (chance is 0.5).",
        " ".join(sentence(n) for n in notes),
    )


def _by_setting(simple: SimpleResult) -> dict:
    return {(s.setting, s.noise): s for s in simple.settings}


def refinement(simple: SimpleResult) -> Claim:
    """Figs. 2-3: data set refinement (setting 3) cuts the mismatches without loss (setting 2)."""
    by = _by_setting(simple)
    parts, checks = [], []
    for noise in NOISE_LEVELS:
        s2, s3 = by[(2, noise)], by[(3, noise)]
        checks.append(s3.mismatches < s2.mismatches)
        kind = "consistent" if noise == 0 else f"noisy ({noise:g})"
        parts.append(
            f"{kind} demonstrator: {s3.mismatches} of {s3.n_instances} with refinement vs "
            f"{s2.mismatches} of {s2.n_instances} without ({s2.unavoidable} unavoidable)"
        )
    human = checks[NOISE_LEVELS.index(HUMAN_NOISE)]
    verdict = REPRODUCED if human and checks[0] else (PARTLY if any(checks) else NOT_REPRODUCED)
    if all(by[(3, n)].mismatches == by[(2, n)].mismatches for n in NOISE_LEVELS):
        parts.append("refinement changed neither count")
    failing = [n for n, ok in zip(NOISE_LEVELS, checks) if not ok]
    return Claim(
        "refinement", "Figs. 2-3",
        "data set refinement cuts the mismatches without loss (1 of 142 vs 10 of 142)",
        verdict, "; ".join(parts) + ".",
        "" if verdict == REPRODUCED else _refinement_analysis(simple, failing),
    )


def _refinement_analysis(simple: SimpleResult, failing: Sequence[float]) -> str:
    by = _by_setting(simple)
    sentences = []
    for noise in failing:
        s2, s3 = by[(2, noise)], by[(3, noise)]
        refined = [r for r in s3.history if r["refined"]]
        settled = (_settled(s2.history, "mismatches_without_loss"),
                   _settled(s3.history, "mismatches_without_loss"))
        gap = s2.mismatches - s2.unavoidable
        text = (f"At noise {noise:g} the original LEARCH ends {count(gap, 'mismatch')} above "
                f"the floor of {s2.unavoidable} unavoidable ones. ")
        if refined:
            first = refined[0]["iteration"]
            dropped = mean([r["n_instances"] - r["n_pairs"] for r in refined])
            text += (f"Refinement is on from iteration {first} and drops {dropped:.0f} of the "
                     f"{s3.n_instances} pairs per iteration on average (the pairs whose "
                     "loss-augmented choice has the demonstration's features); ")
        else:
            first = None
            text += "Refinement never switches on; "
        text += (f"the count without loss keeps its final value from iteration {settled[0]} on "
                 f"without refinement and from iteration {settled[1]} on with it")
        if first is not None and max(settled) < first:
            text += ", before refinement switches on"
        sentences.append(text + ".")
    features = SIMPLE_SETTINGS[1][1]
    floors = " and ".join(f"{by[(2, n)].unavoidable} at noise {n:g}" for n in NOISE_LEVELS)
    sentences.append(
        f"The floor counts demonstrated commands that contradict another demonstration in the "
        f"same world state ({floors}): the demonstrator's smooth style depends on its previous "
        f"move and its noise on a random draw, and `{features}` shows neither."
    )
    before, after, total = PAPER_REFINEMENT
    gaps = ", ".join(f"{by[(2, n)].mismatches - by[(2, n)].unavoidable} (noise {n:g})"
                     for n in NOISE_LEVELS)
    sentences.append(f"The paper's {before} vs {after} of {total} needs an original LEARCH at "
                     f"least {before - after} mismatches above the floor; here it is {gaps}.")
    return " ".join(sentences)


def perception_only_stuck(simple: SimpleResult) -> Claim:
    """Fig. 2c: perception features only learn stops that get the robot stuck."""
    by = _by_setting(simple)
    s1, s2, s3 = (by[(k, HUMAN_NOISE)] for k in (1, 2, 3))
    stops = sum(c == "stop" for c in s1.policy.values())
    stuck = stops > 0 and s1.stuck_rate > 0
    navigates = min(s2.success_rate, s3.success_rate) > s1.success_rate
    notes = []
    if stops == 0:
        notes.append("setting 1 learns no stop in any start cell")
    elif s1.stuck_rate == 0:
        notes.append(f"setting 1's {stops} stop cells leave none of its rollouts stuck")
    if not navigates:
        worse = 2 if s2.success_rate <= s1.success_rate else 3
        notes.append(f"setting {worse} reaches the goal from no more starts than setting 1")
    return Claim(
        "perception-only-stuck", "Fig. 2c",
        "with perception features only the learned stop commands get the agent stuck, while "
        "adding control features lets it navigate",
        grade(stuck, navigates),
        f"setting 1 learns stop in {stops} of {len(s1.policy)} cells and reaches the goal from "
        f"{s1.success_rate:.0%} of the starts ({s1.stuck_rate:.0%} stuck); settings 2 and 3 "
        f"from {s2.success_rate:.0%} and {s3.success_rate:.0%}.",
        " ".join(sentence(n) for n in notes),
    )


# --------------------------------------------------------------------------------------------
# Figs. 4-5


def _timing(commands: Sequence[str]) -> str:
    """'waits 4 ticks and then moves without stopping', from a gateway episode's commands."""
    wait = next((i for i, c in enumerate(commands) if c != "stop"), len(commands))
    later = commands.count("stop") - wait
    start = "moves at once" if wait == 0 else f"waits {wait} ticks before its first move"
    return start + (" and then moves without stopping" if later == 0
                    else f" and stops {later} times after it")


def gateway(g: GatewayResult) -> Claim:
    """Figs. 4-5: the gateway behaviour of the demonstrations, through the gate safely."""
    agree = sum(a == b for a, b in zip(g.commands, g.demo_commands))
    close = agree >= AGREEMENT * len(g.demo_commands)
    behaviour = ("bypasses the yielding agents" if g.figure == 4
                 else "cuts in behind a mid-line agent and follows it")
    analysis = ""
    if not g.passed:
        outcome = ("reaches the waypoint" if g.success else
                   f"does not reach the waypoint within the horizon of {g.scenario.horizon} ticks")
        analysis = (f"The policy {outcome} with {g.collisions} collisions; the demonstrator "
                    f"has {g.demo_collisions}.")
    elif not close:
        differ = next((i for i, (a, b) in enumerate(zip(g.commands, g.demo_commands)) if a != b),
                      min(len(g.commands), len(g.demo_commands)))
        analysis = (f"It passes the gate without collision but with its own timing: the "
                    f"demonstrator {_timing(g.demo_commands)}, the policy {_timing(g.commands)}; "
                    f"their commands first differ at tick {differ}. It was trained on the "
                    f"demonstrations from {len(g.train_starts)} other starts.")
    return Claim(
        g.scenario.name, f"Fig. {g.figure}",
        f"the learned policy {behaviour} and passes the gate without collision",
        grade(g.passed, close),
        f"from the held-out start {g.start} the policy "
        f"{'reaches' if g.success else 'does not reach'} the waypoint beyond the gate in "
        f"{len(g.commands)} ticks with {g.collisions} collisions (demonstrator: "
        f"{len(g.demo_commands)} ticks, {g.demo_collisions} collisions) and agrees with the "
        f"{g.style} demonstrator's commands on {agree} of {len(g.demo_commands)} ticks.",
        analysis,
    )


# --------------------------------------------------------------------------------------------
# Figs. 7 and 10


def goal_features(fig7: Curves) -> Claim:
    """Fig. 7: goal features cut the training error (perception, + control, + goal)."""
    finals = {k: _final(v, "error_without_loss") for k, v in fig7.runs.items()}
    perception_set, control_set, _ = FEATURE_SETS_FIG7
    goal, control, perception = (finals[k] for k in FEATURE_SETS_FIG7[::-1])
    verdict = grade(goal < control, goal < perception, control <= perception)
    analysis = ""
    if verdict != REPRODUCED:
        if goal < min(control, perception):
            order = (f"Goal features do give the lowest error; adding control to perception "
                     f"raises it ({perception:.3f} to {control:.3f}). ")
        else:
            order = (f"Goal features do not give the lowest error ({goal:.3f} against "
                     f"{min(control, perception):.3f}). ")
        tails = _tail_summary(fig7.runs, FEATURE_SETS_FIG7, "error_without_loss")
        analysis = (order + sentence(tails)
                    + f" In `{perception_set}` and `{control_set}` only `done` (the episode is "
                    "over) depends on the waypoints, so those policies cannot tell which way "
                    "the next waypoint lies.")
    return Claim(
        "goal-features", "Fig. 7",
        "goal features cut the training error (perception only highest, then perception + "
        "control, then with goal lowest)",
        verdict,
        f"final training error without loss on complex at N = 1: {perception:.3f} perception "
        f"only, {control:.3f} with control, {goal:.3f} with control and goal.", analysis,
    )


def steps_similar(fig10: Curves) -> Claim:
    """Fig. 10: similar final training errors for every N, N = 1 a little higher."""
    finals = {k: _final(v, "error_without_loss") for k, v in fig10.runs.items()}
    spread = max(finals.values()) - min(finals.values())
    n1 = finals["N=1"]
    others = [v for k, v in finals.items() if k != "N=1"]
    similar, n1_highest = spread <= SIMILAR_RANGE, bool(others) and n1 >= max(others)
    verdict = grade(similar, n1_highest)
    analysis = ""
    if verdict != REPRODUCED:
        highest = max(finals, key=finals.get)
        first = ("The errors are similar" if similar
                 else f"The errors spread over {spread:.3f}, more than {SIMILAR_RANGE}")
        second = ("N=1 ends highest" if n1_highest
                  else "there is no other N" if not others
                  else f"{highest}, not N=1, ends highest")
        joint = ", though " if n1_highest else (", but " if similar else " and ")
        tails = [_tail(rows, "error_without_loss") for rows in fig10.runs.values()]
        steps = [abs(a - b) for tail in tails for a, b in zip(tail, tail[1:])]
        motion = (" The final value is one draw from a moving curve: "
                  + _tail_summary(fig10.runs, list(fig10.runs), "error_without_loss", ranges=True)
                  + (f", and the curves move by {mean(steps):.3f} per iteration on average"
                     if steps else ""))
        analysis = (first + joint + second + "." + motion
                    + ". The error counts the first command of a plan only.")
    return Claim(
        "steps-similar", "Fig. 10",
        "the final training errors are similar for every N, N = 1 a little higher",
        verdict,
        "final training errors " + ", ".join(f"{k} {v:.3f}" for k, v in finals.items())
        + f" (range {spread:.3f}; 'similar' means within {SIMILAR_RANGE}).", analysis,
    )


__all__ = [
    "Claim", "VERDICTS", "claims", "collides_less", "gateway", "goal_features",
    "perception_only_stuck", "refinement", "steps_similar", "trapped_less", "turns_less",
    "why_refinement",
]
