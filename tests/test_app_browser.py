"""End-to-end tests of the app in headless Chromium (DESIGN §6; issue: browser tests).

The server runs in-process on a free port with a temporary data folder and small training
settings; the page is driven by clicks and keys; effects are checked on the Python side (the
data folder, the sessions, the trainer). A screenshot per tab goes to ``test-artifacts/``.
Without Chromium or playwright the tests skip, except under ``CI=true``, where they fail.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from app.gui import HOTKEYS
from app.screenshots import browser_missing, button, launch, open_page, select, shoot, wait_for
from app.server import App, AppSettings
from app.episodes.common import Play
from app.episodes.correct import CorrectPhase
from app.policies import PolicyKind
from app.trainer import TrainSettings
from learch.demos import files as demos_io
from learch.expert.demonstrator import Demonstrator
from learch.core.world import valid_commands

pytestmark = pytest.mark.browser

ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
SCENARIO = "complex"
TRAIN = TrainSettings(steps=(1, 5), initial_iter=4, iter_per_demo=2, batch=2, correction_iter=40)
MODELS_TIMEOUT = 90.0


@pytest.fixture(scope="module")
def browser():
    missing = browser_missing()
    if missing:
        if os.environ.get("CI") == "true":
            pytest.fail(f"browser tests must run in CI: {missing}")
        pytest.skip(missing)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = launch(playwright)
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def app(browser, tmp_path_factory):
    data = tmp_path_factory.mktemp("data")
    app = App(AppSettings(data_dir=data, port=0, scenario=SCENARIO, train=TRAIN,
                          expert_demos=2)).start()
    yield app
    app.stop()


@pytest.fixture
def context(browser):
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    yield context
    context.close()


def models_ready(app):
    trainer = app.trainer
    return wait_for(lambda: trainer.snapshot(SCENARIO, 1) is not None
                    and trainer.snapshot(SCENARIO, 5) is not None, MODELS_TIMEOUT,
                    "the first N=1 and N=5 models")


def saved(app, source=None):
    """The demonstration files in the data folder (not the temporary files of a write)."""
    demos = [demos_io.load_demonstration(p)
             for p in demos_io.demonstration_files(app.state.demos_dir)]
    return [d for d in demos if source is None or d.source == source]


def files(app):
    """The names of the demonstration files in the data folder."""
    return [p.name for p in demos_io.demonstration_files(app.state.demos_dir)]


def check_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000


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
    button(page, "Discard").click()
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
    wait_for(lambda: not (state.demos_dir / uploaded.name).exists(), 10, "the deletion")
    assert len(state.entries()) == count


def test_train_tab(app, context):
    page, view = open_page(context, app)
    trainer = app.trainer
    page.get_by_role("tab", name="Train").click()
    models_ready(app)
    wait_for(lambda: len(view.train.gui_plots[0].data[0]) > 0, 30, "the N=1 curve")
    page.get_by_label("N=2", exact=True).check()
    wait_for(lambda: trainer.steps() == (1, 2, 5), 10, "N=2 to be trained")
    wait_for(lambda: view.train.gui_plots[1].visible, 10, "the N=2 plot")
    page.get_by_label("N=2", exact=True).uncheck()
    wait_for(lambda: trainer.steps() == (1, 5), 10, "N=2 to be dropped")
    assert "Models of complex" in view.train.gui_status.content
    check_png(shoot(page, ARTIFACTS / "train.png"))


def test_compare_tab(app, context):
    models_ready(app)
    page, view = open_page(context, app)
    compare = view.session.compare
    page.get_by_role("tab", name="Compare").click()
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


def test_correct_tab(app, context):
    models_ready(app)
    page, view = open_page(context, app)
    correct = view.session.correct
    page.get_by_role("tab", name="Correct").click()
    wait_for(lambda: correct.policy is not None, 30, "the N=5 model")
    button(page, "Step model").click()
    button(page, "Step model").click()
    wait_for(lambda: len(correct.commands) == 2, 10, "two model ticks")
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
    button(page, "Step model").click()
    wait_for(lambda: len(correct.commands) == 3, 10, "the retrained model's tick")
    assert correct.commands[2] == other
    check_png(shoot(page, ARTIFACTS / "correct.png"))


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
        page.get_by_role("tab", name="Train").click()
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
