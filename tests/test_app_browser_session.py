"""A scripted browser session that tries to lose demonstrations (issue 18, "done when"):
reloads with a recording in progress, a key after a reload, a Scenario change during a
recording, two tabs, an upload made twice, a delete and its undo, a label, the table sorted,
a trim whose original is kept and one whose original goes to the trash (and comes back with
Undo), a second server on the data folder. At the end every demonstration it made is saved
and loads, and the drafts are gone.

Prints ``made N, saved M`` for the report. Chromium as in test_app_browser.py.
"""

from __future__ import annotations

import re

import pytest

from waiting import wait_for
from learch_app.gui import PANEL_WIDTH
from learch_app.screenshots import button, open_page, select
from learch_app.server import App, AppSettings
from learch_app.trainer import TrainSettings
from learch.core.errors import UserError
from learch.demos import files as demos_io
from learch.expert.demonstrator import Demonstrator

from app_browser_setup import SentCommands, reload

pytestmark = pytest.mark.browser

SCENARIO = "complex"
TRAIN = TrainSettings(steps=(1,), initial_iter=2, iter_per_demo=1, batch=2)


@pytest.fixture(scope="module")
def app(browser, tmp_path_factory):
    app = App(AppSettings(data_dir=tmp_path_factory.mktemp("data"), port=0, scenario=SCENARIO,
                          train=TRAIN, expert_demos=2)).start()
    yield app
    app.stop()


def keys(sent: SentCommands, page, episode, pressed: str) -> None:
    """Press ``pressed`` on the world, one key at a time, each handled by the server before the
    next. A key the page did not send within 5 s (the focus lost to a redraw after a save or a
    reload) is pressed again after a click on the world, once; a key sent is never pressed again
    (it may be slow to arrive on a loaded machine), and the count of commands must match
    exactly."""
    before = len(episode.view().commands)
    for k, key in enumerate(pressed, start=1):
        for attempt in range(2):
            frames = sent.count(page)
            page.mouse.click(PANEL_WIDTH + 300, 400)
            page.keyboard.press(key)
            if sent.wait_sent(page, frames, 5):
                break
            if attempt:
                raise AssertionError(f"key {key}: the page sent no command, twice")
        wait_for(lambda: len(episode.view().commands) == before + k, 30, f"key {key}")
    assert len(episode.view().commands) == before + len(pressed), f"keys {pressed}"


def finish(page, app, episode, made: list) -> None:
    commands, start = tuple(episode.commands), episode.start
    count = len(app.state.entries())
    button(page, "Finish").click()
    # saved, and the next recording begun (the episode saves, then restarts, in one step)
    wait_for(lambda: len(app.state.entries()) == count + 1 and not episode.view().commands, 30,
             "the save")
    made.append((episode.scenario.name, start, commands))


def record_through_reloads(sent, page, app, view, made: list):
    """Demonstrations 1-5: a reload during a recording and a key before resuming, a
    Scenario change during a recording (kept as a draft); the page's view at the end."""
    demo = view.session.demonstrate
    keys(sent, page, demo, "ili")
    finish(page, app, demo, made)  # 1

    keys(sent, page, demo, "ili")  # reload during a recording, then a key before resuming
    view = reload(page, app)
    demo = view.session.demonstrate
    button(page, "Resume draft").wait_for()
    keys(sent, page, demo, "l")
    button(page, "Resume draft").click()  # the 1-key recording stays a draft
    wait_for(lambda: len(demo.commands) == 3, 30, "the resume")
    finish(page, app, demo, made)  # 2
    wait_for(lambda: demo.view().draft is not None, 30, "the other draft offered")
    button(page, "Resume draft").click()
    wait_for(lambda: len(demo.commands) == 1, 30, "the second resume")
    finish(page, app, demo, made)  # 3

    keys(sent, page, demo, "il")  # a Scenario change during a recording
    select(page, "Scenario", "trap")
    button(page, "Change Scenario, keep the draft").click()
    wait_for(lambda: demo.view().scenario.name == "trap", 30, "the scenario change")
    keys(sent, page, demo, "kk")
    finish(page, app, demo, made)  # 4
    wait_for(lambda: demo.view().draft is not None, 30, "the draft of complex offered")
    button(page, "Resume draft").click()
    wait_for(lambda: demo.view().scenario.name == SCENARIO and len(demo.commands) == 2,
             30, "the draft of complex")
    finish(page, app, demo, made)  # 5
    return view


def two_tabs(sent, context, page, app, view, made: list) -> None:
    """Demonstrations 6-7: tab A records while tab B finishes its own."""
    demo = view.session.demonstrate
    other_page, other = open_page(context, app)
    assert other.session.demonstrate.view().draft is None
    keys(sent, page, demo, "i")
    keys(sent, other_page, other.session.demonstrate, "li")
    finish(other_page, app, other.session.demonstrate, made)  # 6
    finish(page, app, demo, made)  # 7
    other_page.close()


def upload_twice(page, app, tmp_path, made: list):
    """Demonstration 8: the same file uploaded twice, saved once; the demonstration."""
    expert = Demonstrator(style="lining").demonstrate(app.state.scenario(SCENARIO), seed=9)
    path = demos_io.save_demonstration(expert, tmp_path)
    for attempt in range(2):
        count = len(app.state.entries())
        with page.expect_file_chooser() as chooser:
            button(page, "Upload demonstration").click()
        chooser.value.set_files(str(path))
        if attempt == 0:
            wait_for(lambda: len(app.state.entries()) == count + 1, 30, "the upload")
            made.append((SCENARIO, expert.start, tuple(expert.commands)))  # 8
        else:
            page.get_by_text("already saved as").first.wait_for(timeout=10_000)
            assert len(app.state.entries()) == count
    return expert


def delete_and_undo(page, app) -> None:
    count = len(app.state.entries())
    button(page, "Delete").click()
    button(page, "Move to trash").click()
    wait_for(lambda: len(app.state.entries()) == count - 1, 30, "the delete")
    button(page, "Undo delete").click()
    wait_for(lambda: len(app.state.entries()) == count, 30, "the undo")


def label_and_sort(page, app, view, expert) -> str:
    """A label on the uploaded file (stored in it), then the table sorted by length, longest
    first; the uploaded file's name."""
    uploaded = next(e.name for e in app.state.entries() if e.demo.source == expert.source
                    and tuple(e.demo.commands) == tuple(expert.commands))
    select(page, "Saved file", uploaded)
    wait_for(lambda: view.saved.gui_pick.value == uploaded, 30, "the pick")
    select(page, "Label", "review")
    wait_for(lambda: demos_io.load_demonstration(app.state.demos_dir / uploaded).label
             == "review", 30, "the label in the file")

    select(page, "Sort by", "length")
    page.get_by_label("Descending", exact=True).check()
    wait_for(lambda: view.saved.gui_descending.value, 30, "descending")
    wait_for(lambda: "length ▼" in view.saved.gui_table.content, 30, "the sorted table")
    lengths = {e.name: len(e.demo.commands) for e in app.state.entries()}
    shown = re.findall(r'<tr[^>]* title="([^"]+)"', view.saved.gui_table.content)
    assert sorted(shown) == sorted(lengths)
    assert [lengths[n] for n in shown] == sorted(lengths.values(), reverse=True)
    return uploaded


def trim(page, app, view, first: int, last: int) -> int:
    """Ticks ``first..last`` of the file picked, saved as a new file; the count before."""
    count = len(app.state.entries())
    # The two numbers are set on the page's handles: typed into viser 1.1.1's number fields, a
    # value reached the server in some runs only (about one in two on a loaded machine, with
    # retries); the Trim button and its confirmation below are the browser's.
    view.saved.gui_trim_from.value = first
    view.saved.gui_trim_to.value = last
    page.get_by_label("Trim to tick", exact=True).wait_for()
    button(page, "Trim").click()
    wait_for(lambda: len(app.state.entries()) == count + 1, 30, "the trimmed copy")
    return count


def trims(page, app, view, expert, uploaded: str, made: list) -> None:
    """Demonstrations 9 and 10: ticks 2..10 of the upload, Cancel keeps the original; then
    ticks 0..5, the original moved to the trash once confirmed, and brought back by Undo."""
    trim(page, app, view, 2, 10)
    button(page, "Cancel").click()
    assert uploaded in {e.name for e in app.state.entries()}
    made.append((SCENARIO, expert.start, tuple(expert.commands[:10])))  # 9

    count = trim(page, app, view, 0, 5)
    made.append((SCENARIO, expert.start, tuple(expert.commands[:5])))  # 10
    button(page, "Move the original to trash").click()
    wait_for(lambda: uploaded not in {e.name for e in app.state.entries()}, 30, "the original")
    assert len(app.state.entries()) == count and (app.state.trash_dir / uploaded).is_file()
    button(page, "Undo delete").click()
    wait_for(lambda: uploaded in {e.name for e in app.state.entries()}, 30, "the undo")


def test_a_session_that_tries_to_lose_demonstrations_loses_none(app, browser, tmp_path):
    made: list = []
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    sent = SentCommands(context)  # before the context's first page
    try:
        page, view = open_page(context, app)
        view = record_through_reloads(sent, page, app, view, made)
        two_tabs(sent, context, page, app, view, made)
        expert = upload_twice(page, app, tmp_path, made)
        delete_and_undo(page, app)
        uploaded = label_and_sort(page, app, view, expert)
        trims(page, app, view, expert, uploaded, made)
        with pytest.raises(UserError, match="already served by process"):
            App(AppSettings(data_dir=app.settings.data_dir, port=0))  # a second server
    finally:
        context.close()

    files = demos_io.demonstration_files(app.state.demos_dir)
    loaded = [demos_io.load_demonstration(p) for p in files]  # every file loads
    saved = [(d.scenario.name, d.start, tuple(d.commands)) for d in loaded
             if not d.source.startswith("expert:smooth")]
    print(f"\nmade {len(made)} demonstrations, {len(saved)} saved "
          f"(+{len(loaded) - len(saved)} seeded expert ones)")
    assert sorted(saved) == sorted(made) and len(made) == 10
    assert not any(app.state.data_dir.glob("drafts/*/*.json"))  # no recording left behind
