"""The words on the page (docs/design.md §6): status lines, messages, help, Markdown tables.

Pure functions of the episodes' frozen views and the trainer's statuses, so that what the page
says is tested without a browser. Refusals are not here: an :class:`~learch_app.errors.AppError`
carries its own one-line message from where it is raised.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable, Sequence

from learch_app.episodes.demonstrate import DemoPhase

if TYPE_CHECKING:  # pragma: no cover
    from learch_app.drafts import Draft
    from learch_app.episodes.common import Figures
    from learch_app.provenance import Provenance
    from learch_app.episodes.compare import CompareView, SideView
    from learch_app.episodes.correct import CorrectView, Retrained
    from learch_app.episodes.demonstrate import DemonstrateView
    from learch_app.slots import SlotStatus
    from learch_app.store import DemoEntry
    from learch.core.world import World

TITLE = ("**learch-nav**: multi-step LEARCH (Yu & Wang 2014): demonstrate, train, compare N=1 "
         "with N=5, correct.")
LEARNER_NOTES = {
    "paper": "Models: the paper's method (`serve --learner safe`: the collision-free "
             "configuration).",
    "safe": "Models: the collision-free configuration (step-shared cost, route-aware goal, "
            "turn feature, under the shield; `serve --learner paper`: the paper's method).",
}


def title(learner: str) -> str:
    """The line at the top of the panel: what the app is, and which models it trains."""
    return f"{TITLE} {LEARNER_NOTES.get(learner, '')}".strip()
KEYS_HELP = ("Keys: **I** up, **J** left, **K** down, **L** right, **Space** stop, **U** undo. "
             "They drive the activity shown: Demonstrate, or Correct once you have taken "
             "over. After choosing from a list, click the world first: until then the list "
             "keeps the keyboard and the keys type into it.")
DELETE_BODY = ("The file moves to the data folder's trash folder (**Undo delete** brings it "
               "back). The models go on without it.")
PLAN_HELP = ("**Show plans**: the N-step plan each LEARCH policy chooses at the tick shown "
             "(its predicted cells 1..N, the agents' predicted cells, a predicted collision "
             "ringed red) and, around the robot, the cost of each first command (green: "
             "chosen). Only the first command is executed; the policy plans again next tick.")
CORRECT_HELP = (
    "The model drives; pause it at any tick with **Take over**, drive with the "
    "command buttons or keys, then **Hand back**. Your stretch, with the ticks "
    "before it, is saved as a `correction` demonstration and joins training; "
    "the page then shows the retrained model's command at the take-over tick. "
    "A correction shorter than the model's N is extended by the model's own next "
    "commands to N commands (the model needs N demonstrated commands to learn from "
    "one tick). A correction weighs as many demonstrations of its stretch, and the "
    "model retrains until your fix holds: replayed from the start, it keeps clear of "
    "the trouble it was heading for (where none was ahead: until it takes your "
    "command), or gives up after a few batches and says so. The retrained model is "
    "driven from the scenario's training starts: while a fix breaks them it trains "
    "on, and a correction that still breaks them is rolled back and the page says "
    "so; **Keep correction** trains on it anyway. Drive past the trouble first.")


def markdown_table(header: Sequence[object], rows: Iterable[Sequence[object]]) -> str:
    """A Markdown table with every column left-aligned, its headers included (without
    alignment markers the page centres headers over left-aligned values)."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |", "|" + ":---|" * len(header)]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def command_label(command: str) -> str:
    """A command as written on its button (``up`` -> ``Up``)."""
    return command.capitalize()


def no_model(label: str) -> str:
    return f"{label}: no model yet"


# ---------------------------------------------------------------------------- Demonstrate


def _ending(world: "World") -> str:
    return "reached the last waypoint" if world.done else "reached the horizon"


def demo_status(view: "DemonstrateView") -> str:
    world = view.world
    if view.watching is not None:
        w = view.watching
        shown = w.worlds[w.shown_index]
        return (f"**Watching** `{w.name}` ({w.source}): tick {shown.tick} of "
                f"{w.worlds[-1].tick}. Your recording waits: **Back to recording**.")
    if view.phase is DemoPhase.ENDED:
        return (f"**Episode over: the robot {_ending(world)}.** Press **Finish** to save it "
                f"or **Discard** to drop it.")
    return (f"Recording on **{view.scenario.name}** from {list(view.start)}: tick "
            f"{world.tick}, {len(view.commands)} command(s). {view.scenario.description}")


def draft_offer(draft: "Draft", waiting: int = 1) -> str:
    more = f" ({waiting - 1} older draft(s) of this tab after it)" if waiting > 1 else ""
    return (f"**A recording was left unfinished**: {len(draft.commands)} command(s) on "
            f"**{draft.scenario}** from {list(draft.start)} (last change {draft.updated})"
            f"{more}. **Resume draft** picks it up where it stopped; a recording in progress "
            f"is kept as a draft.")


def listed_start(index: int, position) -> str:
    """A listed start of the scenario in the Start dropdown (``default`` is the first)."""
    return f"start {index + 1} ({position[0]}, {position[1]})"


def drop_draft_body(draft: "Draft") -> str:
    return (f"The draft of {len(draft.commands)} command(s) on **{draft.scenario}** from "
            f"{list(draft.start)} is deleted for good.")


def change_keeps_draft_body(what: str, commands: int) -> str:
    return (f"Changing {what} starts a new recording. The {commands} command(s) recorded "
            f"so far are kept as a draft of this tab: **Resume draft** brings them back.")


def discard_body(commands: int) -> str:
    return f"The recording in progress ({commands} command(s)) is dropped; nothing is saved."


def demo_end_notice(world: "World") -> tuple[str, str, str]:
    """Title, body and colour of the notification when an episode has ended by itself."""
    return ("Episode over", f"The robot {_ending(world)}. Finish saves it, Discard drops it.",
            "green" if world.done else "yellow")


def saved_notice(entry: "DemoEntry") -> str:
    return f"{entry.name} ({len(entry.demo)} commands) joins training."


def deleted_notice(name: str, trashed) -> str:
    where = f"moved to {trashed}" if trashed is not None else "it was gone already"
    return f"{name}: {where}. **Undo delete** in Saved demonstrations brings it back."


def label_notice(name: str, label: str | None) -> str:
    return (f"{name}: labelled **{label}** (stored in the file)." if label is not None
            else f"{name}: label removed.")


def trimmed_notice(name: str, entry: "DemoEntry", first: int, last: int) -> str:
    return f"Ticks {first}..{last} of {name} saved as {entry.name}; it joins training."


def trim_original_body(name: str, entry: "DemoEntry") -> str:
    return (f"The trimmed copy is saved as **{entry.name}**. The original **{name}** is still "
            f"saved and still trains. Move it to the trash (**Undo delete** brings it back), "
            f"or Cancel to keep both.")


def uploaded_notice(filename: str, entry: "DemoEntry") -> str:
    return f"{filename} saved as {entry.name}; it joins training."


def saved_counts(counts: dict[tuple[str, str], int], warnings: Sequence[str]) -> str:
    """The Saved demonstrations folder: counts per scenario and source, skipped files."""
    if counts:
        lines = [markdown_table(["scenario", "source", "count"],
                                [(s, k, c) for (s, k), c in counts.items()])]
    else:
        lines = ["No saved demonstrations yet."]
    if warnings:
        lines += ["", *(f"- skipped: {w}" for w in warnings)]
    return "\n".join(lines)


# ---------------------------------------------------------------------------- Train


def rate_line(asked: float, reached: float | None) -> str:
    """One short line under the speed slider (one line whatever it says, so nothing below it
    moves; whole ticks, so it changes seldom): the rate a replay reaches."""
    if reached is None:
        return f"Reached: – of {asked:g} ticks/s (shown while playing)"
    if reached < 0.9 * asked:
        return f"Reached **{reached:.0f}** of {asked:g} ticks/s: slower to compute"
    return f"Reached **{reached:.0f}** of {asked:g} ticks/s"


def export_progress(kind: str, drawn: int, frames: int) -> str:
    if drawn >= frames:
        return f"All {frames} frames drawn; encoding the {kind}..."
    return f"Drawing frame {drawn} of {frames} of the {kind}..."


def export_done(name: str, frames: int, size: int) -> str:
    return f"`{name}`: {frames} frames, {size / 1024:.0f} kB, sent to your downloads."


def plan_costs(label: str, plan) -> str:
    """One line per plan shown: its commands and each first command's cost (the scene's cost
    bars, in numbers big enough to read; the chosen one in bold)."""
    if plan is None:
        return f"{label}: no plan"
    costs = " · ".join((f"**{c} {v:.3g}**" if c == plan.chosen else f"{c} {v:.3g}")
                       for c, v in plan.costs.items())
    return f"{label} plans {', '.join(plan.commands)}; first-command costs: {costs}"


def plans_table(lines: list[str]) -> str:
    if not lines:
        return ""
    return "**Plans shown, costs of each first command** (lower is better)\n\n" + \
        "\n".join(f"- {line}" for line in lines)


LAST_STEP_REFUSED = "At least one N is trained: tick another N before unticking this one."


GOAL_WORDS = {"fix": "the fix holds: replayed from the start, the model keeps clear of the "
              "trouble it was heading for, and breaks none of the training starts",
              "first": "the model takes your command",
              "stretch": "the model takes every command of your stretch"}


def retrain_progress(status: "SlotStatus | None") -> str:
    """How far a correction's retrain has got (the learning model's published status)."""
    if status is None:
        return "retraining: waiting for the trainer"
    if status.correction is not None:
        trained, limit = status.correction
        until = GOAL_WORDS.get(status.goal, GOAL_WORDS["first"])
        return (f"retraining: iteration {trained + 1 if status.busy else trained} of at most "
                f"{limit} (it stops as soon as {until})")
    if status.checking:
        return "retrained; checking the new model from the training starts (roll-back check)"
    return "retraining: " + (status.error or status.state.value)


def train_status(scenario: str, statuses: Sequence["SlotStatus"], paused: bool,
                 teacher: dict[int, int] | None = None) -> str:
    """The models' table; ``teacher``: each N's teacher ticks (the commands a teacher drove in
    the demonstrations it learned from, docs/design.md §8)."""
    head = f"**Models of {scenario}**" + (" — training paused" if paused else "")
    teacher = teacher or {}
    rows = []
    for s in statuses:
        per = f"{s.seconds_per_iteration:.2f}" if s.seconds_per_iteration is not None else "-"
        seen = f"{s.demonstrations} of {s.saved}" + (f", behind by {s.behind}" if s.behind
                                                      else "")
        state = s.error or (retrain_progress(s) if s.correction is not None or s.checking
                            else s.state.value)
        rows.append((s.n, s.iterations, s.instances, per, seen, teacher.get(s.n, "-"),
                     s.pending, state))
    table = markdown_table(["N", "iterations", "instances", "s / iteration",
                            "trained on (of saved)", "teacher ticks", "waiting", "state"], rows)
    return "\n".join([head, "", table])


# ---------------------------------------------------------------------------- Compare


def side_note(side: "SideView") -> str:
    """The note in a side's world header."""
    if side.error:
        return "failed"
    return "" if side.has_policy else "no model yet"


def missing_models(view: "CompareView") -> str:
    """What a side without a model needs, and how to get it."""
    names = [s.key.label for s in view.sides if not s.has_policy]
    scenario = view.scenario.name
    return (f"**No model yet** for {', '.join(dict.fromkeys(names))} on **{scenario}**: "
            f"no model trained yet. Record demonstrations of {scenario} in **Demonstrate** "
            f"(or upload some, or write expert ones with `learch-nav demo --scenario "
            f"{scenario} --expert --count 4 --out <data>/demonstrations`); **Train** then "
            f"trains the checked N within a minute, and this side picks the model up.")


def compare_summary(view: "CompareView") -> str:
    """Markdown: the figures of both sides at the tick shown (an end-of-episode summary once
    both are over and the last tick is shown); what is missing when a side has no model."""
    shown = view.shown
    if all(not s.has_policy for s in shown) and view.last_index == 0:
        return missing_models(view)
    figs = [s.figures() for s in shown]
    table = [
        ("outcome", [f.outcome.value for f in figs]),
        ("tick", [str(f.tick) for f in figs]),
        ("waypoints reached", [f"{f.waypoints}/{f.n_waypoints}" for f in figs]),
        ("collisions (avoidable)", [f"{f.collisions} ({f.avoidable_collisions})" for f in figs]),
        ("direction changes", [str(f.direction_changes) for f in figs]),
        ("stuck", ["yes" if f.stuck else "no" for f in figs]),
        ("asked for help", [asked_cell(s) for s in shown]),
    ]
    rows = markdown_table(["", *(s.key.label for s in view.sides)],
                          [[name, *values] for name, values in table])
    at_end = view.over and view.shown_index == view.last_index
    title = "**End of episode**" if at_end else "**Live figures**"
    if view.cursor is not None:
        title = f"**Tick {view.shown_index} of {view.last_index}** (stepped back)"
    notes = [s.error or f"{s.key.label}: no model trained yet" for s in shown
             if s.error or not s.has_policy]
    if at_end:
        notes = [verdict(s.key.label, f) for s, f in zip(shown, figs)
                 if not (s.error or not s.has_policy)] + notes
    return "\n".join([title, "", rows, *(["", *notes] if notes else [])])


def asked_cell(side: "SideView") -> str:
    """How often a side's robot asked for help, by reason (``-``: a policy not watched)."""
    if side.asks is None:
        return "-"
    reasons: dict[str, int] = {}
    for request in side.asks:
        reasons[request.reason] = reasons.get(request.reason, 0) + 1
    detail = ", ".join(f"{reason} {count}" for reason, count in reasons.items())
    return f"{len(side.asks)}" + (f" ({detail})" if detail else "")


def when(seconds: float | None) -> str:
    if seconds is None:
        return "not saved yet"
    import datetime

    return datetime.datetime.fromtimestamp(seconds).strftime("%Y-%m-%d %H:%M:%S")


def provenance_line(p: "Provenance | None", label: str) -> str:
    """Which model version plays: ``LEARCH N=5: 60 iterations on 4 demonstrations, trained
    2026-01-01 12:00:00``."""
    if p is None:
        return f"{label}: no model yet"
    if p.parts:
        return f"{label}: " + "; ".join(provenance_line(part, f"N={part.key.n}")
                                        for part in p.parts)
    if p.iterations is None and p.demonstrations is None and p.trained is None:
        return f"{label}: scripted, no training"
    parts = []
    if p.iterations is not None:
        parts.append(f"{p.iterations} iterations")
    if p.demonstrations is not None:
        parts.append(f"on {p.demonstrations} demonstration(s)")
    parts.append(f"trained {when(p.trained)}")
    return f"{label}: " + " ".join(parts)


def compare_models(view: "CompareView") -> str:
    """The model versions of both sides."""
    return "\n".join(f"- {provenance_line(s.provenance, s.key.label)}" for s in view.sides)


def verdict(label: str, f: "Figures") -> str:
    """One line of the end-of-episode summary."""
    if f.done:
        text = f"reached the last waypoint at tick {f.tick}"
    elif f.timed_out:
        text = f"ran out of time at tick {f.tick} after reaching {f.waypoints}/{f.n_waypoints}"
    else:
        text = f"stopped at tick {f.tick} after reaching {f.waypoints}/{f.n_waypoints}"
    extra = [f"{f.collisions} collision(s), {f.avoidable_collisions} of them avoidable",
             f"{f.direction_changes} direction change(s)"]
    if f.stuck:
        extra.append(f"stuck ({f.longest_stall} ticks without progress)")
    return f"- **{label}** {text}; " + ", ".join(extra) + "."


# ---------------------------------------------------------------------------- Correct


def takeover_message(tick: int, before: str, reason: str = "chosen") -> str:
    why = ""
    if reason.startswith("asked:"):
        asked = reason[len("asked:"):]
        why = f" The robot asked for help here: {HELP_REASON_WORDS.get(asked, asked)}."
    return (f"You drive from tick {tick} (the model would go {before}).{why} Give commands, "
            f"then Hand back.")


HELP_REASON_WORDS = {
    "no-safe-plan": "no collision-free move",
    "predicted-collision": "its plan runs into an agent it could avoid",
    "stall": "no progress",
    "small-margin": "two moves look almost as good",
    "novel": "a situation unlike its demonstrations",
}


def asking_message(request) -> str:
    """The panel's line when the robot asks for help (play has paused)."""
    return (f"**The robot asks for help at tick {request.tick}:** {request.detail} "
            f"**Take over** to drive from here, or **Go on** to let it carry on.")


def declined_message(request, declined: int) -> str:
    return (f"You let the robot go on at tick {request.tick} ({request.reason}); "
            f"{declined} request(s) declined in this episode.")


def fix_line(fix) -> str:
    """Whether a correction's fix held (:class:`learch.teach.fix.FixCheck`), and the retrain
    time."""
    timing = f"Retrained in {fix.seconds:.1f} s."
    if fix.trouble is None:
        return (f"{timing} Before your correction the model had no avoidable collision or "
                f"stall ahead of tick {fix.takeover}: nothing to check.")
    if fix.recurred is None:
        return (f"{timing} **The fix held:** {fix.trouble.words} is gone (the retrained model "
                f"replayed from the start, to tick {fix.replayed_to}).")
    return (f"{timing} **The fix did not hold:** {fix.recurred.words} (replayed from the "
            f"start; the model had been heading for {fix.trouble.words}). Take over again to "
            f"repeat the correction.")


def verdict_line(verdict) -> str:
    """The roll-back check after a correction's retrain (:class:`learch_app.slots.Verdict`)."""
    if verdict.rolled_back:
        return (f"**This correction broke {verdict.broken} of {verdict.starts} training "
                f"start(s): rolled back.** The model is as it was before it; "
                f"{verdict.name} stays saved. **Keep correction** trains on it anyway.")
    if verdict.broken:
        return (f"Checked on {verdict.starts} training start(s): the retrained model did "
                f"worse on {verdict.broken} but no worse overall, so the correction is kept.")
    return (f"Checked on {verdict.starts} training start(s): the correction broke none, "
            f"kept.")


def rolled_back_message(verdict, seconds: float) -> str:
    return (f"Retrained in {seconds:.1f} s, then driven from the training starts: this "
            f"correction broke {verdict.broken} of {verdict.starts} of them (the goal no "
            f"longer reached, or more avoidable collisions), so it was rolled back.")


def kept_message(verdict) -> str:
    return (f"Keeping {verdict.name}: the model trains on it again, without the roll-back "
            f"check.")


def handback_message(name: str, tick: int, taken: int, n: int, extended: int) -> str:
    """What the page says once a correction of ``taken`` commands is saved."""
    note = ""
    if extended:
        note = (f" Your correction had {taken} command(s), shorter than N={n}: the model's "
                f"own next {extended} command(s) were appended so that it makes a training "
                f"instance.")
    elif taken < n:
        note = f" The episode ended after {taken} command(s), fewer than N={n}."
    return f"Saved correction {name} from tick {tick}.{note}"


def retrained_message(r: "Retrained") -> str:
    if r.after != r.before:
        outcome = "its command changed"
    else:  # the fix line says whether the trouble is gone
        outcome = ("your first command was the model's own" if r.human == r.before
                   else "its command did not change within the retraining budget")
    return (f"At tick {r.tick} the model chose {r.before} before retraining and chooses "
            f"{r.after} now (you chose {r.human}): {outcome}. Play to watch it drive on "
            f"from there.")


def correct_message(message) -> str:
    """The words of a Correct episode's message (:class:`learch_app.episodes.correct.Message`)."""
    if message is None:
        return ""
    from learch_app.episodes.correct import Say

    words = {Say.NO_MODEL: no_model, Say.ASKING: asking_message, Say.DECLINED: declined_message,
             Say.REFUSED: str, Say.TAKEN_OVER: takeover_message,
             Say.HANDED_BACK: handback_message, Say.RETRAINED: retrained_message,
             Say.ROLLED_BACK: rolled_back_message, Say.KEPT: kept_message}
    return words[message.say](*message.args)


def correct_status(view: "CorrectView") -> str:
    shown = view.shown
    where = f"tick {shown.tick}"
    if view.cursor is not None:
        where += f" of {view.world.tick} (stepped back: Take over here rewrites what follows)"
    from learch.evaluation.episodes import avoidable_collisions

    played = view.worlds[: view.shown_index + 1]
    lines = [f"**{view.phase.value.capitalize()}** at {where}: {shown.collisions} "
             f"collision(s), {avoidable_collisions(played)} of them avoidable. The robot "
             f"asked for help {view.asked} time(s), {view.declined} declined.",
             provenance_line(view.provenance, view.key.label)]
    if view.message is not None:
        lines.append(correct_message(view.message))
    if view.fix is not None:
        lines.append(fix_line(view.fix))
    if view.verdict is not None:
        lines.append(verdict_line(view.verdict))
    if view.phase.value == "retraining":
        lines.append(f"**{retrain_progress(view.retraining).capitalize()}**")
    if view.retrained is not None:
        r = view.retrained
        after = r.after if r.after is not None else "(retraining...)"
        lines.append(markdown_table(["at tick", "you", "model before", "model after"],
                                    [(r.tick, r.human, r.before, after)]))
    return "\n\n".join(lines)

