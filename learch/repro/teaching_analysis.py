"""The closing analysis of "Interactive teaching" (docs/design.md §8), written from the numbers of
a run so that it is regenerated with them: where corrections did not help, and why.

Every sentence reads a number of the run (the tables of :mod:`learch.repro.teaching`, the
corrections' records, the diagnosis of :mod:`learch.repro.teaching_diagnosis` when given);
comparisons are worded from the comparison (``did worse than``, ``matched``), never fixed
in advance. The scripted demonstrator stands in for the teacher in every number.
"""

from __future__ import annotations

import math
from typing import Sequence

from learch.teach import report
from learch.teach.loop import rates


def _f(value: float, digits: int = 2) -> str:
    return "-" if value is None or math.isnan(value) else f"{value:.{digits}f}"


def _mean(values) -> float:
    values = [float(v) for v in values if not math.isnan(float(v))]
    return sum(values) / len(values) if values else math.nan


def at_budget(rows: Sequence[dict], ticks_of: dict, protocol: str, learner: str,
              metric: str, fraction: float = 1.0) -> float:
    """The mean over seeds of ``metric`` at ``fraction`` of each seed's budget."""
    curves = [(seed, c) for (p, lr, seed), c in report.sessions(rows).items()
              if p == protocol and lr == learner]
    return _mean([report.value_at(c, fraction * ticks_of[s], metric) for s, c in curves])


def asked_verdict(rows, ticks_of, learner: str) -> str:
    """The issue's target for ``asked`` against ``demos`` at 100% of the budget."""
    demos = {m: at_budget(rows, ticks_of, "demos", learner, m)
             for m in ("success_rate", "avoidable_collisions")}
    asked = {m: at_budget(rows, ticks_of, "asked", learner, m)
             for m in ("success_rate", "avoidable_collisions", "teacher_ticks")}
    if any(math.isnan(v) for v in (*demos.values(), *asked.values())):
        return f"{learner}: not measured"
    share = asked["teacher_ticks"] / _mean(ticks_of.values())
    met = (asked["success_rate"] >= demos["success_rate"] and share <= 0.5
           and asked["avoidable_collisions"] <= demos["avoidable_collisions"])
    words = "met" if met else "missed"
    if met and demos["success_rate"] == 0:
        words = "met only vacuously (both at 0.00 success: it says nothing)"
    return (f"{learner}: `asked` reached held-out success {_f(asked['success_rate'])} with "
            f"{share:.0%} of the budget's teacher ticks and {_f(asked['avoidable_collisions'])} "
            f"avoidable collisions per episode, against `demos` at 100%: "
            f"{_f(demos['success_rate'])} and {_f(demos['avoidable_collisions'])}; target "
            f"{words}")


def _compare(a: float, b: float) -> str:
    if math.isnan(a) or math.isnan(b):
        return "could not be compared with"
    return "did worse than" if a < b else ("matched" if a == b else "did better than")


def _no_takeover(run: dict, family: str, learner: str) -> str:
    """A note when ``asked`` never took over (its sessions are the seed demonstrations')."""
    rounds = [len(r["rows"]) - 1 for k, r in run["results"].items()
              if k[0] == family and k[1] == "asked" and k[2] == learner]
    if rounds and not any(rounds):
        return (" (no take-over in any seed: the robot never asked from the training starts, "
                "so `asked` is the model of the 2 seed demonstrations)")
    return ""


def family_bullet(run: dict, family: str, main: Sequence[str]) -> str:
    from learch.repro.teaching import family_rows

    sizes = run["sizes"]
    rows = family_rows(run["results"], family, main)
    ticks_of = {s: run["budgets"][(family, s)] for s in range(sizes.seeds)}
    parts = []
    for learner in sizes.learners:
        demos = at_budget(rows, ticks_of, "demos", learner, "success_rate")
        corr = at_budget(rows, ticks_of, "corrections", learner, "success_rate")
        corr_ticks = at_budget(rows, ticks_of, "corrections", learner, "teacher_ticks")
        same = at_budget(rows, ticks_of, "demos", learner, "success_rate",
                         corr_ticks / _mean(ticks_of.values()) if not math.isnan(corr_ticks)
                         else math.nan)
        stuck = at_budget(rows, ticks_of, "corrections", learner, "stuck_rate")
        if math.isnan(demos):
            parts.append(f"{learner}: not measured")
            continue
        parts.append(
            f"{learner}: 8 whole demonstrations left held-out success at {_f(demos)}; the "
            f"`corrections` protocol reached {_f(corr)} (stuck {_f(stuck)}) with "
            f"{_f(corr_ticks, 0)} teacher ticks, and {_compare(corr, same)} `demos` at the "
            f"same ticks ({_f(same)}). " + asked_verdict(rows, ticks_of, learner)
            + _no_takeover(run, family, learner))
    return f"- **{family}.** " + " ".join(p if p.endswith(".") else p + "." for p in parts)


def rates_bullet(run: dict, corrections: Sequence[dict], main: Sequence[str]) -> list[str]:
    from learch.repro.teaching import demo_regressions, family_rows

    sizes = run["sizes"]
    lines = []
    for learner in sizes.learners:
        mine = [c for c in corrections if c["protocol"] in main and c["learner"] == learner]
        ran = [k for k in run["results"] if k[2] == learner and k[1] in ("corrections", "asked")]
        if not mine:
            if ran:
                lines.append(f"- **{learner} learner:** no correction in its {len(ran)} "
                             f"`corrections`/`asked` sessions: from every training start it "
                             f"neither stumbled where the teacher would see it nor asked, so "
                             f"those sessions ended after the seed demonstrations.")
            continue
        r = rates(mine)
        held = [c for c in mine if c["held"]]
        lines.append(
            f"- **Fix and regression rates, {learner} learner** ({r['corrections']} corrections "
            f"of `corrections` and `asked`): fix rate {_f(r['fix_rate'])} (target 0.9), "
            f"regression rate {_f(r['regression_rate'])} (target 0.05). The goal the page "
            f"trains for (the teacher's first command at the take-over world) held in "
            f"{len(held)} of {len(mine)} within the iteration budget; fix rate "
            f"{_f(rates(held)['fix_rate'])} where it held, "
            f"{_f(rates([c for c in mine if not c['held']])['fix_rate'])} where it was given up.")
    noise = ", ".join(
        f"{f} {_f(demo_regressions(family_rows(run['results'], f, ['demos'], 'paper')))}"
        for f in sizes.families)
    lines.append(f"- **The regression rule is noisy at this size** (3 held-out episodes per "
                 f"round): applied to the paper learner's whole demonstrations it flags {noise} "
                 f"of rounds.")
    for variant in sizes.variants:
        if not variant.label.endswith(("rollback", "fix")):
            continue
        base = variant.label.rsplit(" ", 1)[0]
        handling = ("the goal `fix` and the roll-back, the page's handling now"
                    if variant.label.endswith("fix") else "goal `first`, the page's before")
        guarded = [c for c in corrections if c["protocol"] == variant.label]
        plain = [c for c in corrections if c["protocol"] == base and c["learner"] == "paper"
                 and c["family"] in (variant.families or sizes.families)]
        if not guarded:
            lines.append(f"- **{variant.label}:** not run.")
            continue
        g, p = rates(guarded), rates(plain)
        back = sum(bool(c["rolled_back"]) for c in guarded)
        kept = rates([c for c in guarded if not c["rolled_back"]])
        lines.append(
            f"- **Roll-back (`{variant.label}`: {handling}):** {g['corrections']} "
            f"corrections, {back} rolled back; fix rate {_f(g['fix_rate'])} and regression "
            f"rate {_f(g['regression_rate'])}, against {_f(p['fix_rate'])} and "
            f"{_f(p['regression_rate'])} for `{base}` without it ({p['corrections']}). A "
            f"rolled-back correction leaves the model as it was, so it counts as not fixed; "
            f"of the {kept['corrections']} kept, {_f(kept['fix_rate'])} fixed and "
            f"{_f(kept['regression_rate'])} regressed: the check sees the training starts "
            f"only, and a kept correction can still change the held-out episodes. Held-out "
            f"success after the last round: "
            + "; ".join(f"{f} {_f(_last(run, f, variant.label))} with it, "
                        f"{_f(_last(run, f, base))} without"
                        for f in (variant.families or sizes.families)) + ".")
    return lines


def _last(run: dict, family: str, label: str, learner: str = "paper",
          metric: str = "success_rate") -> float:
    """The mean over seeds of ``metric`` after each session's last round."""
    return _mean([float(r["rows"][-1][metric]) for k, r in run["results"].items()
                  if k[0] == family and k[1] == label and k[2] == learner and r["rows"]])


def diagnosis_bullets(diagnosis: Sequence[dict] | None) -> list[str]:
    """The candidates of issue item 2 from the diagnosis records (one per correction and
    variant, :mod:`learch.repro.teaching_diagnosis`)."""
    if not diagnosis:
        return ["- **Why corrections hurt:** no diagnosis records in this run."]
    by: dict[str, list[dict]] = {}
    for d in diagnosis:
        by.setdefault(d["variant"], []).append(d)
    page = by.get("page", [])

    def share(records, field):
        return sum(str(r[field]) in ("True", "1", "true") for r in records)

    def mean(records, field):
        return _mean([float(r[field]) for r in records])

    lines = [f"- **Why corrections hurt: the candidates measured** (the first corrections of "
             f"`corrections` sessions, {len(page)} of them, each retrained from the same model "
             f"in several ways; `teaching_diagnosis.csv`):"]
    if page:
        lines.append(
            f"  - *Mid-episode corrections contradicting the demonstrations:* the demonstrations' "
            f"own instances mismatched (first command, without loss) {mean(page, 'old_before'):.3f} "
            f"before and {mean(page, 'old_after'):.3f} after the correction's retrain (mean); the "
            f"correction's instances {mean(page, 'new_before'):.3f} and "
            f"{mean(page, 'new_after'):.3f}. Instances whose demonstrated sequence has a rival "
            f"with another first command and identical features (no cost can tell them apart): "
            f"{int(sum(float(r['identical']) for r in page))} of "
            f"{int(sum(float(r['instances']) for r in page))}.")
    for name, words in (("w1", "weight 1"), ("w100", "weight 100"),
                        ("norefine", "refinement off"), ("stretch", "the stretch goal"),
                        ("fix", "the fix goal (no roll-back)"),
                        ("step1", "step size 1 from the correction on")):
        mine = by.get(name, [])
        if mine:
            lines.append(
                f"  - *{words}* (against the headline handling: weight 25, refinement auto, "
                f"goal first): "
                f"goal held {share(mine, 'held')} of {len(mine)} (page {share(page, 'held')}), "
                f"fixed {share(mine, 'fixed')} (page {share(page, 'fixed')}), regressed "
                f"{share(mine, 'regressed')} (page {share(page, 'regressed')}).")
    if page:
        lines.append(
            f"  - *The instances an N=5 correction makes:* a 12-tick take-over makes "
            f"{_f(mean(page, 'instances'), 0)} instances (one per tick with N demonstrated "
            f"commands after it), weighed 25 times; the step size when it joins is "
            f"{mean(page, 'eta'):.3f} (1/sqrt of the iterations so far), against 1 at the "
            f"first iteration.")
    return lines


def analysis(run: dict, corrections: Sequence[dict], main: Sequence[str],
             diagnosis: Sequence[dict] | None = None) -> list[str]:
    """The section's closing analysis (module docstring)."""
    sizes = run["sizes"]
    parts = ["### Where corrections did not help, and why", "",
             "Written by `learch.repro.teaching_analysis` from the numbers above (regenerated "
             "with them); the scripted demonstrator stands in for the person, "
             f"{sizes.seeds} seeds, small samples (3 held-out episodes per round: one episode "
             "moves success by 0.33).", ""]
    parts += [family_bullet(run, family, main) for family in sizes.families]
    parts += rates_bullet(run, corrections, main)
    parts += diagnosis_bullets(diagnosis)
    parts.append("")
    return parts


__all__ = ["analysis", "asked_verdict", "at_budget", "diagnosis_bullets"]
