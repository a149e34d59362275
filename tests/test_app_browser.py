"""End-to-end tests of the app in headless Chromium (docs/design.md §6; issue: browser tests).

The server runs in-process on a free port with a temporary data folder and small training
settings; the page is driven by clicks and keys; effects are checked on the Python side (the
data folder, the sessions, the trainer). A screenshot per tab goes to ``test-artifacts/``.
Without Chromium or playwright the tests skip, except under ``CI=true``, where they fail.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from waiting import wait_for
from learch_app.gui import HOTKEYS
from learch_app.screenshots import button, open_page, select, shoot, show_activity
from learch_app.episodes.common import Play
from learch_app.episodes.correct import CorrectPhase
from learch_app.policies import PolicyKind
from learch.demos import files as demos_io
from learch.expert.demonstrator import Demonstrator
from learch.core.world import valid_commands
from learch.teach.help import HelpMonitor, HelpThresholds


from app_browser_setup import (
    ARTIFACTS,
    SCENARIO,
    MODELS_TIMEOUT,
    app,
    context,
    models_ready,
    saved,
    files,
    check_png,
)

pytestmark = pytest.mark.browser


def test_first_start_has_expert_demonstrations(app):
    experts = [d for d in saved(app) if d.source.startswith("expert")]
    assert len(experts) == 2 and all(d.scenario.name == SCENARIO for d in experts)


def test_demonstrate_by_clicks_and_keys(app, context):
    page, view = open_page(context, app)
    demo = view.session.demonstrate
    button(page, "Up").click()
    wait_for(lambda: demo.world.tick == 1, 10, "Up to take a tick")
    page.keyboard.press("l")  # L: right
    wait_for(lambda: demo.commands == ["up", "right"], 10, "the L key")
    page.keyboard.press("u")  # U: undo
    wait_for(lambda: demo.commands == ["up"], 10, "the U key")
    # the start (1, 1) is next to the left wall: Left is refused and changes nothing
    button(page, "Left").click()
    page.get_by_text("Left is refused").first.wait_for(timeout=10_000)
    assert demo.commands == ["up"]
    before = set(files(app))
    button(page, "Finish").click()
    wait_for(lambda: len(set(files(app)) - before) == 1, 10, "the demonstration file")
    (new,) = set(files(app)) - before
    recorded = demos_io.load_demonstration(app.state.demos_dir / new)
    assert recorded.source == "human" and recorded.commands == ("up",)
    assert recorded.start == recorded.scenario.starts[0]
    wait_for(lambda: demo.world.tick == 0, 10, "a new episode")
    page.keyboard.press("i")
    wait_for(lambda: demo.world.tick == 1, 10, "the I key")
    check_png(shoot(page, ARTIFACTS / "demonstrate.png"))


def test_quick_keys_keep_their_order(app, context):
    """Keys pressed quickly are recorded in the order pressed (viser runs plain callbacks in a
    thread pool, which gives no order; the page queues input events per tab).

    Buttons are not pressed quickly here: viser's page throttles button messages (50 ms) and
    keeps only the last one of a burst, so machine-speed clicks can be lost on the page side.
    """
    page, view = open_page(context, app)
    demo = view.session.demonstrate
    expert = Demonstrator("smooth").demonstrate(demo.scenario, start=demo.start, seed=0)
    commands = list(expert.commands[:40])
    for command in commands:
        key = HOTKEYS[command]
        page.keyboard.press("Space" if key == "space" else key.lower())
    wait_for(lambda: len(demo.commands) >= len(commands), 20, "every command")
    assert demo.commands == commands
    button(page, "Discard").click()  # a second click confirms: no recording lost by mistake
    button(page, "Discard for good").click()
    wait_for(lambda: demo.world.tick == 0, 10, "the discard")


def test_download_upload_delete(app, context, tmp_path):
    page, view = open_page(context, app)
    state = app.state
    name = view.saved.gui_pick.value
    with page.expect_download() as download:
        button(page, "Download").click()
    assert Path(download.value.path()).read_bytes() == state.read(name)

    count = len(state.entries())
    with page.expect_file_chooser() as chooser:
        button(page, "Upload demonstration").click()
    chooser.value.set_files(files=[{"name": "broken.yaml", "mimeType": "text/plain",
                                    "buffer": b"scenario: [unclosed"}])
    page.get_by_text("broken.yaml").first.wait_for(timeout=10_000)
    assert len(state.entries()) == count
    # viser's own "File uploaded successfully" (it closes itself after 4 s) is taken away
    # beside the app's "Upload refused"
    page.get_by_text("File uploaded successfully").wait_for(state="detached", timeout=2_500)

    other = Demonstrator(style="lining").demonstrate(state.scenario(SCENARIO), seed=7)
    path = demos_io.save_demonstration(other, tmp_path)
    with page.expect_file_chooser() as chooser:
        button(page, "Upload demonstration").click()
    chooser.value.set_files(str(path))
    wait_for(lambda: len(state.entries()) == count + 1, 10, "the upload to be saved")
    uploaded = wait_for(lambda: next((e for e in state.entries()
                                      if e.demo.source == "expert:lining"), None), 5, "upload")

    wait_for(lambda: uploaded.name in view.saved.gui_pick.options, 10, "the list to refresh")
    select(page, "Saved file", uploaded.name)
    wait_for(lambda: view.saved.gui_pick.value == uploaded.name, 10, "the selection")
    button(page, "Delete").click()
    button(page, "Cancel").click()  # the first click only asks
    page.wait_for_timeout(300)
    assert (state.demos_dir / uploaded.name).exists()
    # the same file again: "already saved as ...", not saved, not trained twice
    with page.expect_file_chooser() as chooser:
        button(page, "Upload demonstration").click()
    chooser.value.set_files(str(path))
    page.get_by_text(f"already saved as {uploaded.name}").first.wait_for(timeout=10_000)
    assert len(state.entries()) == count + 1
    content = state.read(uploaded.name)
    button(page, "Delete").click()
    button(page, "Move to trash").click()
    wait_for(lambda: not (state.demos_dir / uploaded.name).exists(), 10, "the deletion")
    assert len(state.entries()) == count
    assert (state.trash_dir / uploaded.name).read_bytes() == content
    button(page, "Undo delete").click()
    wait_for(lambda: (state.demos_dir / uploaded.name).exists(), 10, "the undo")
    assert len(state.entries()) == count + 1 and state.read(uploaded.name) == content
    assert not (state.trash_dir / uploaded.name).exists()
    button(page, "Undo delete").wait_for(state="hidden")  # one delete, one undo
    wait_for(lambda: view.saved.gui_pick.value == uploaded.name, 10, "the pick")
    button(page, "Delete").click()
    button(page, "Move to trash").click()
    wait_for(lambda: len(state.entries()) == count, 10, "the deletion")


def test_train_tab(app, context):
    page, view = open_page(context, app)
    trainer = app.trainer
    show_activity(page, view, "Train")
    models_ready(app)
    wait_for(lambda: 1 in view.train.gui_plots and len(view.train.gui_plots[1].data[0]) > 0,
             30, "the N=1 curve")
    page.get_by_label("N=2", exact=True).check()
    wait_for(lambda: trainer.steps() == (1, 2, 5), 10, "N=2 to be trained")
    # regression: the plot of a newly ticked N stayed empty until a reload (it was created
    # hidden); it is created once N=2 has a curve, and shows it
    wait_for(lambda: 2 in view.train.gui_plots and view.train.gui_plots[2].visible
             and len(view.train.gui_plots[2].data[0]) > 0, 60, "the N=2 plot")
    page.get_by_text("N=2: the paper's three errors per iteration").wait_for(timeout=10_000)
    page.get_by_label("N=2", exact=True).uncheck()
    wait_for(lambda: trainer.steps() == (1, 5), 10, "N=2 to be dropped")
    assert "Models of complex" in view.train.gui_status.content
    check_png(shoot(page, ARTIFACTS / "train.png"))


def test_compare_tab(app, context):
    models_ready(app)
    page, view = open_page(context, app)
    compare = view.session.compare
    show_activity(page, view, "Compare")
    wait_for(lambda: all(side.policy is not None for side in compare.sides), 30,
             "both sides to have a model")
    assert [side.key.n for side in compare.sides] == [1, 5]
    button(page, "Step").click()
    wait_for(lambda: all(len(side.worlds) == 2 for side in compare.sides), 10, "one step")
    button(page, "Play").click()
    wait_for(lambda: min(len(s.worlds) for s in compare.sides) > 5 or compare.over, 30,
             "the replay to run")
    button(page, "Pause").click()
    wait_for(lambda: compare.play is Play.PAUSED, 10, "the pause")
    assert "LEARCH N=1" in view.compare.gui_summary.content
    check_png(shoot(page, ARTIFACTS / "compare.png"))
    select(page, "Right", "Demonstrator")
    wait_for(lambda: compare.sides[1].key.kind is PolicyKind.DEMONSTRATOR, 10, "the switch")
    button(page, "Reset").click()
    wait_for(lambda: all(len(side.worlds) == 1 for side in compare.sides), 10, "the reset")


def test_compare_and_correct_offer_the_shield_and_the_adaptive_policy(app, context):
    """The policies beyond the paper (issue: safe and adaptive navigation) are chosen from
    the page's dropdowns and drive: their plans are drawn and the figures count avoidable
    collisions."""
    from learch.policies import Adaptive, LearchPolicy

    models_ready(app)
    page, view = open_page(context, app)
    compare, correct = view.session.compare, view.session.correct
    show_activity(page, view, "Compare")
    select(page, "Left", "Adaptive N=1/5 + shield")
    select(page, "Right", "LEARCH N=5 + shield")
    wait_for(lambda: isinstance(compare.sides[0].policy, Adaptive)
             and isinstance(compare.sides[1].policy, LearchPolicy)
             and compare.sides[1].policy.safety == "shield", 20, "the new policies")
    button(page, "Step").click()
    wait_for(lambda: all(len(side.worlds) == 2 for side in compare.sides), 10, "one step")
    assert all(side.plans[0] is not None for side in compare.sides)
    wait_for(lambda: "collisions (avoidable)" in view.compare.gui_summary.content, 10,
             "the figures")
    show_activity(page, view, "Correct")
    select(page, "Model", "Adaptive N=1/5 + shield")
    wait_for(lambda: isinstance(correct.policy, Adaptive), 20, "the adaptive model")
    button(page, "Step model").click()
    wait_for(lambda: len(correct.worlds) == 2, 10, "the model's step")


class Quiet:
    """A help monitor that never asks (for the tests of a take-over the person chooses)."""

    def __init__(self, policy, *args, **kwargs):
        pass

    def check(self, world):
        return None

    def reset(self, world):
        pass


EAGER = HelpThresholds(margin=math.inf, novelty=math.inf, stall_ticks=10 ** 6)
"""Thresholds at which the robot asks at every tick with two first commands to choose from."""


def test_correct_tab(app, context, monkeypatch):
    monkeypatch.setattr("learch_app.episodes.correct.HelpMonitor", Quiet)
    models_ready(app)
    page, view = open_page(context, app)
    correct = view.session.correct
    show_activity(page, view, "Correct")
    wait_for(lambda: correct.policy is not None, 30, "the N=5 model")
    button(page, "Step model").click()
    button(page, "Step model").click()
    wait_for(lambda: len(correct.commands) == 2, 10, "two model ticks")
    controls_y = button(page, "Hand back").bounding_box()["y"]
    button(page, "Take over").click()
    wait_for(lambda: correct.phase is CorrectPhase.TAKEN_OVER, 10, "the take-over")
    other = next(c for c in valid_commands(correct.world) if c != correct.before)
    button(page, other.capitalize()).click()
    wait_for(lambda: len(correct.commands) == 3, 10, "the person's command")
    before = set(files(app))
    button(page, "Hand back").click()
    wait_for(lambda: len(set(files(app)) - before) == 1, 10, "the correction file")
    (new,) = set(files(app)) - before
    demo = demos_io.load_demonstration(app.state.demos_dir / new)
    assert demo.source == "correction"
    assert demo.instances_from == 2 and demo.commands[2] == other and len(demo.commands) >= 5
    wait_for(lambda: correct.phase is CorrectPhase.RETRAINED, MODELS_TIMEOUT, "retraining")
    # the page promises the retrained model's command at the take-over tick, retrained until
    # it is the person's: it says so, and the model drives on from there with that command
    assert (correct.retrained.before, correct.retrained.after) == (correct.before, other)
    page.get_by_text("before retraining").first.wait_for(timeout=10_000)
    page.get_by_text("its command changed").first.wait_for(timeout=10_000)
    assert correct.world.tick == 2
    # regression: the controls jumped down as the status text grew; it is below them now
    assert button(page, "Hand back").bounding_box()["y"] == controls_y
    button(page, "Step model").click()
    wait_for(lambda: len(correct.commands) == 3, 10, "the retrained model's tick")
    assert correct.commands[2] == other
    check_png(shoot(page, ARTIFACTS / "correct.png"))


def test_correct_takes_over_where_the_robot_asked(app, context, monkeypatch):
    """The robot asks (play pauses, the panel says why), Go on declines, Take over at the tick
    asked saves ``asked:<reason>``, and after the retrain the page says whether the fix held.
    The monitor asks at every tick here (``EAGER``, ``repeat``) so the ticks are known;
    which reason fires where is tested on worlds made for each (tests/test_help.py)."""
    monkeypatch.setattr("learch_app.episodes.correct.HelpMonitor",
                        lambda policy: HelpMonitor(policy, EAGER, repeat=True))
    models_ready(app)
    page, view = open_page(context, app)
    correct = view.session.correct
    show_activity(page, view, "Correct")
    wait_for(lambda: correct.policy is not None, 30, "the N=5 model")
    button(page, "Play model").click()
    wait_for(lambda: correct.asking is not None, 10, "the robot to ask")
    assert correct.play is Play.PAUSED and correct.world.tick == 0
    page.get_by_text("The robot asks for help at tick 0").first.wait_for(timeout=10_000)
    for tick in (1, 2):  # Go on, twice: the robot drives on and asks again
        button(page, "Go on").click()
        wait_for(lambda: correct.asking is not None and correct.asking.tick == tick, 10,
                 f"the request at tick {tick}")
    assert correct.view().declined == 2 and len(correct.commands) == 2
    reason = correct.asking.reason
    check_png(shoot(page, ARTIFACTS / "correct-asks.png"))
    button(page, "Take over").click()
    wait_for(lambda: correct.phase is CorrectPhase.TAKEN_OVER, 10, "the take-over")
    page.get_by_text("The robot asked for help here").first.wait_for(timeout=10_000)
    other = next(c for c in valid_commands(correct.world) if c != correct.before)
    button(page, other.capitalize()).click()
    wait_for(lambda: len(correct.commands) == 3, 10, "the person's command")
    before = set(files(app))
    button(page, "Hand back").click()
    wait_for(lambda: len(set(files(app)) - before) == 1, 10, "the correction file")
    (new,) = set(files(app)) - before
    demo = demos_io.load_demonstration(app.state.demos_dir / new)
    assert demo.takeover_reason == f"asked:{reason}"
    assert (demo.instances_from, demo.handback, demo.teacher_ticks) == (2, 3, 1)
    wait_for(lambda: correct.phase is CorrectPhase.RETRAINED, MODELS_TIMEOUT, "retraining")
    page.get_by_text("Retrained in").first.wait_for(timeout=10_000)
    fix = correct.view().fix
    assert fix is not None and fix.takeover == 2
    check_png(shoot(page, ARTIFACTS / "correct-fix.png"))


def test_readable_at_1280x800(app, browser):
    """Regressions: notifications were cut off at the right edge (the panel was too wide),
    and table headers were centred over left-aligned values."""
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page, view = open_page(context, app)
        button(page, "Left").click()  # the start (1, 1) is next to the left wall
        note = page.locator(".mantine-Notifications-notification").filter(
            has_text="Left is refused")
        note.wait_for(timeout=10_000)
        box = note.bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= 1280
        show_activity(page, view, "Train")
        table = page.locator("table").filter(has_text="s / iteration")
        table.wait_for(timeout=10_000)
        aligns = table.evaluate("""t => [...t.querySelectorAll('tr')].map(
            r => [...r.children].map(c => getComputedStyle(c).textAlign))""")
        assert len(aligns) >= 2 and all(row == aligns[0] for row in aligns)
        check_png(shoot(page, ARTIFACTS / "train-1280.png"))
    finally:
        context.close()


def test_two_tabs_have_their_own_episodes(app, context):
    first, view_a = open_page(context, app)
    second, view_b = open_page(context, app)
    assert view_a.session is not view_b.session
    humans = len(saved(app, "human"))
    for _ in range(3):
        button(first, "Up").click()
        button(second, "Right").click()
    wait_for(lambda: view_a.session.demonstrate.commands == ["up"] * 3, 10, "tab one")
    wait_for(lambda: view_b.session.demonstrate.commands == ["right"] * 3, 10, "tab two")
    button(first, "Finish").click()
    button(second, "Finish").click()
    wait_for(lambda: len(saved(app, "human")) == humans + 2, 10, "both demonstrations")
    commands = {d.commands for d in saved(app, "human")}
    assert ("up",) * 3 in commands and ("right",) * 3 in commands


