"""The scene's layout and the Train tab's honesty in headless Chromium (docs/design.md §6):
Train's five worlds inside the canvas at 1280x800 (read from the screenshot's pixels), the
last N refused in one message, a newly ticked N's curves drawn without a reload.

Without Chromium or playwright the tests skip, except under ``CI=true``, where they fail.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from learch.render import image as render
from waiting import wait_for

from learch_app.screenshots import dismiss_webgl_notice, open_page, shoot, show_activity
from learch_app.server import App, AppSettings
from learch_app.trainer import TrainSettings

from app_browser_setup import reload

pytestmark = pytest.mark.browser

ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
SCENARIO = "complex"
TRAIN = TrainSettings(steps=(1, 2, 3, 4, 5), initial_iter=2, iter_per_demo=1, batch=1)


@pytest.fixture(scope="module")
def app(browser, tmp_path_factory):
    app = App(AppSettings(data_dir=tmp_path_factory.mktemp("data"), port=0, scenario=SCENARIO,
                          train=TRAIN, expert_demos=1)).start()
    yield app
    app.stop()


def five_models(app) -> None:
    wait_for(lambda: all(app.trainer.snapshot(SCENARIO, n) for n in range(1, 6)), 180,
             "the five first models")


def scene_canvas(page) -> dict:
    """The bounding box of viser's scene canvas (the biggest canvas on the page)."""
    return page.evaluate("""() => { const c = [...document.querySelectorAll('canvas')]
        .sort((a, b) => b.clientWidth * b.clientHeight - a.clientWidth * a.clientHeight)[0];
        const r = c.getBoundingClientRect();
        return {x: r.x, y: r.y, width: r.width, height: r.height}; }""")


def header_boxes(view, canvas: dict) -> list[tuple[int, int, int, int]]:
    """Where each world's header lands on the page, ``(x0, y0, x1, y1)``, if the scene shows
    one picture pixel per page pixel around the canvas's centre (the fitted view)."""
    cx, cy = canvas["x"] + canvas["width"] / 2, canvas["y"] + canvas["height"] / 2
    boxes = []
    for nodes, marks in zip(view.scene._worlds, view.scene.shown_marks):
        ox, oy = nodes.origin
        x0, y0, x1, y1 = dict(marks.sprites)["header"].box
        boxes.append((round(cx + ox + x0), round(cy - oy + y0), round(cx + ox + x1),
                      round(cy - oy + y1)))
    return boxes


def header_share(pixels: np.ndarray, box) -> float:
    """The share of the box's pixels in the header's colour (its text covers the rest)."""
    x0, y0, x1, y1 = box
    part = pixels[y0:y1, x0:x1].astype(int)
    return float((np.abs(part - np.array(render.HEADER)).max(axis=2) <= 10).mean())


def test_train_with_five_n_fits_the_canvas_at_1280x800(app, browser):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page, view = open_page(context, app)
        dismiss_webgl_notice(page)
        five_models(app)
        show_activity(page, view, "Train")
        wait_for(lambda: len(view.scene.shown_sizes) == 5, 60, "five worlds in the scene")
        canvas = scene_canvas(page)
        wait_for(lambda: view.scene.canvas() == (round(canvas["width"]), round(canvas["height"])),
                 20, "the canvas size reported")
        path = ARTIFACTS / "train-5n-1280.png"

        def drawn():
            boxes = header_boxes(view, canvas)
            shoot(page, path)
            with Image.open(path) as image:
                pixels = np.asarray(image.convert("RGB"))
            return boxes if len(boxes) == 5 and \
                all(header_share(pixels, b) > 0.6 for b in boxes) else None

        try:
            boxes = wait_for(drawn, 60, "five headers drawn where the layout puts them")
        except AssertionError:
            print("shown", view.scene.shown_sizes, view.session.visible, header_boxes(view, canvas))
            raise
        assert len(boxes) == 5 and view.scene.columns < 5  # a grid, not one row
        for x0, y0, x1, y1 in boxes:
            assert canvas["x"] <= x0 and x1 <= canvas["x"] + canvas["width"]
            assert canvas["y"] <= y0 and y1 <= canvas["y"] + canvas["height"]
        page.keyboard.press("i")  # refused outside Demonstrate and Correct: a notification
        toast = page.locator(".mantine-Notifications-notification").last
        toast.wait_for(timeout=10_000)
        note = toast.bounding_box()
        for x0, y0, x1, y1 in boxes:  # the notification covers no header
            assert note["y"] + note["height"] <= y0 or note["x"] + note["width"] <= x0 \
                or x1 <= note["x"] or y1 <= note["y"], (note, (x0, y0, x1, y1))
    finally:
        context.close()


def test_unticking_the_last_n_is_refused_in_one_message(app, browser, caplog):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page, view = open_page(context, app)
        show_activity(page, view, "Train")
        trainer = app.trainer
        for n in (2, 3, 4, 5):  # no wait between: a redraw for one leaves the next alone
            page.get_by_label(f"N={n}", exact=True).uncheck()
        wait_for(lambda: trainer.steps() == (1,), 20, "only N=1 trained")
        page.get_by_label("N=1", exact=True).click()
        note = page.locator(".mantine-Notifications-notification").filter(
            has_text="At least one N is trained")
        note.wait_for(timeout=10_000)
        assert "Something went wrong" not in page.content()
        wait_for(lambda: view.train.gui_steps[0].value, 10, "N=1 ticked again")
        assert trainer.steps() == (1,)
        assert not [r for r in caplog.records if r.exc_info]
    finally:
        for n in (2, 3, 4, 5):
            page.get_by_label(f"N={n}", exact=True).check()
        wait_for(lambda: trainer.steps() == (1, 2, 3, 4, 5), 20, "every N back")
        context.close()


def test_two_n_unticked_in_quick_succession_both_stay_unticked(app, browser):
    """Issue 18 (found in CI): the redraw for the first click reset the second box, clicked
    meanwhile. Two boxes clicked one right after the other, no wait between, in rounds (the
    trainer redraws the tab meanwhile): both end up unticked, at the server and on the page,
    and ticked again the same way."""
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    trainer, page = app.trainer, None
    try:
        page, view = open_page(context, app)
        five_models(app)  # each click redraws the scene's worlds: the page's thread is busy
        show_activity(page, view, "Train")
        boxes = {n: page.get_by_label(f"N={n}", exact=True) for n in range(1, 6)}
        for first, second in ((2, 3), (4, 5), (3, 4)):
            for ticked in (False, True):
                trainer.train_more(SCENARIO, iterations=20)  # the trainer publishes meanwhile
                pair = [boxes[first].element_handle(), boxes[second].element_handle()]
                page.evaluate("([a, b]) => { a.click(); b.click(); }", pair)  # no wait between
                wanted = {first, second} if ticked else set()
                wait_for(lambda: {first, second} & set(trainer.steps()) == wanted, 20,
                         f"N={first} and N={second} {'ticked' if ticked else 'unticked'}")
                for n in (first, second):
                    wait_for(lambda: view.train.gui_steps[n - 1].value is ticked, 20,
                             f"the N={n} box at the server")
                    wait_for(lambda: boxes[n].is_checked() is ticked, 20,
                             f"the N={n} box on the page")
                assert trainer.steps() == tuple(n for n in range(1, 6)
                                                if n not in {first, second} or ticked)
    finally:
        for n in range(1, 6):
            if page is not None and n not in trainer.steps():
                page.get_by_label(f"N={n}", exact=True).check()
                wait_for(lambda: n in trainer.steps(), 20, f"N={n} ticked")
        context.close()


def test_a_newly_ticked_n_draws_its_curves_without_a_reload(app, browser):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page, view = open_page(context, app)
        five_models(app)
        show_activity(page, view, "Train")
        page.get_by_label("N=3", exact=True).uncheck()
        wait_for(lambda: 3 not in app.trainer.steps(), 20, "N=3 dropped")
        page.get_by_label("N=3", exact=True).check()
        wait_for(lambda: 3 in app.trainer.steps(), 20, "N=3 ticked")
        title = page.get_by_text("N=3: the paper's three errors per iteration")
        title.wait_for(timeout=30_000)
        plot = page.locator(".uplot").filter(has=title)
        red = (0xd6, 0x27, 0x28)  # the "error with loss" curve

        def curve_drawn():
            picture = plot.first.screenshot()
            import io
            with Image.open(io.BytesIO(picture)) as image:
                pixels = np.asarray(image.convert("RGB")).astype(int)
            return int((np.abs(pixels - np.array(red)).max(axis=2) <= 30).sum()) > 20

        wait_for(curve_drawn, 60, "the N=3 curve drawn in its plot")
    finally:
        context.close()


def test_no_command_button_moves_when_the_draft_offer_goes(app, browser):
    """Regression: the command buttons jumped ~93 px when the draft offer above them went (a
    click aimed at Down opened Discard). The offer and the status now come after them."""
    from learch_app.screenshots import button

    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page, view = open_page(context, app)
        page.keyboard.press("i")
        page.keyboard.press("l")
        wait_for(lambda: view.session.demonstrate.commands == ["up", "right"], 10, "two keys")
        fresh = reload(page, app)
        button(page, "Resume draft").wait_for(timeout=10_000)
        names = ("Up", "Right", "Undo", "Finish", "Discard")
        offered = {name: button(page, name).bounding_box() for name in names}
        button(page, "Resume draft").click()
        wait_for(lambda: fresh.session.demonstrate.commands == ["up", "right"], 10,
                 "the draft resumed")
        button(page, "Resume draft").wait_for(state="hidden", timeout=10_000)
        page.wait_for_timeout(500)
        for name in names:
            assert button(page, name).bounding_box() == offered[name], name
        button(page, "Discard").click()
        button(page, "Discard for good").click()
        wait_for(lambda: fresh.session.demonstrate.commands == [], 10, "the discard")
    finally:
        context.close()


def test_the_player_is_in_view_when_it_starts(app, browser):
    """Regression: `Watch the saved file picked` (low in the panel) started a player at the
    top of the panel, out of view. The player takes the button's place now, and nothing
    above it moves (Undo, Finish and Discard are greyed out, not hidden, while watching)."""
    from learch_app.screenshots import button

    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page, view = open_page(context, app)
        wait_for(lambda: view.saved.gui_pick.value != "(none)", 20, "a saved file to pick")
        watch = button(page, "Watch the saved file picked")
        watch.evaluate("e => e.scrollIntoView({block: 'center'})")
        page.wait_for_timeout(300)
        before = watch.bounding_box()
        watch.click()
        wait_for(lambda: view.session.demonstrate.view().watching is not None, 10, "watching")
        record = button(page, "Back to recording")
        record.wait_for(timeout=10_000)
        page.wait_for_timeout(500)
        box = record.bounding_box()
        assert 0 <= box["y"] and box["y"] + box["height"] <= 800, box
        assert abs(box["y"] - before["y"]) <= 20  # where the button was
        record.click()
        wait_for(lambda: view.session.demonstrate.view().watching is None, 10, "recording")
    finally:
        context.close()
