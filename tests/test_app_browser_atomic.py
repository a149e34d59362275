"""One click, one change of the canvas (issue 18, "honest timing"; docs/design.md §6): in headless
Chromium, a tick's layers reach the scene in one update, so the canvas changes in one
animation frame, not in pieces (a picture repainted or a node moved a frame before the rest).

The page's canvas is read at every animation frame (viser draws with
``preserveDrawingBuffer``), at half size, and compared with the frame before
(``benchmarks/scene_pieces.py`` prints the same counts). Software rendering changes a few
pixels now and then with nothing sent (a one-pixel column flickers at the perception window
for a second after a move), so a frame counts as a change when more pixels changed than
:func:`threshold` allows, from a quiet period measured first in the same page. The page is
opened with viser's ``fixedDpr=1``: on a slow machine viser otherwise lowers the canvas's
resolution by itself (its adaptive pixel ratio, logged as "[Performance] Setting DPR"), which
changes every pixel of the world in one frame and is no part of a tick.
"""

from __future__ import annotations

import pytest

from waiting import wait_for
from learch_app.screenshots import activity_button, button, dismiss_webgl_notice
from learch_app.server import App, AppSettings
from learch_app.trainer import TrainSettings

pytestmark = pytest.mark.browser

FIRST = "Up"
CLICKS = ("Right", "Up", "Right", "Up", "Right", "Up", "Right", "Right")
"""After :data:`FIRST`, from the start of ``complex``: the goal arrow turns on most ticks, an
agent stops, and the last click runs into an agent (a collision cross, the robot and the
header marked)."""
QUIET_FRAMES = 40
SETTLED_FRAMES = 12
"""A click's frames are counted once this many frames in a row changed nothing above the
threshold (and the server has sent the tick)."""
FLOOR = 40
"""The least threshold (pixels of the half-size canvas): a tick changes thousands."""

WATCH = """() => { window.__frames = []; const c = [...document.querySelectorAll('canvas')]
  .sort((a, b) => b.width * b.height - a.width * a.height)[0];
  const off = document.createElement('canvas');
  off.width = Math.ceil(c.width / 2); off.height = Math.ceil(c.height / 2);
  const ctx = off.getContext('2d', {willReadFrequently: true}); let prev = null;
  const loop = () => {
    ctx.drawImage(c, 0, 0, off.width, off.height);
    const d = new Uint32Array(ctx.getImageData(0, 0, off.width, off.height).data.buffer);
    let n = 0;
    if (prev) { for (let i = 0; i < d.length; i++) if (prev[i] !== d[i]) n++; }
    prev = d; window.__frames.push(n); requestAnimationFrame(loop); };
  requestAnimationFrame(loop); }"""
"""Records, per animation frame, how many pixels of the half-size canvas changed."""


@pytest.fixture(scope="module")
def app(browser, tmp_path_factory):
    train = TrainSettings(steps=(1,), initial_iter=2, iter_per_demo=1, batch=1)
    app = App(AppSettings(data_dir=tmp_path_factory.mktemp("data"), port=0, scenario="complex",
                          train=train, expert_demos=1)).start()
    yield app
    app.stop()


def open_fixed_dpr(browser, app):
    """The page at 1280x800 with viser's adaptive pixel ratio off; ``(context, page, view)``."""
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    before = set(app.views)
    page = context.new_page()
    page.goto(app.url.rstrip("/") + "/?fixedDpr=1")
    (client_id,) = wait_for(lambda: tuple(set(app.views) - before)[:1], 30,
                            "the page to connect")
    activity_button(page, "Demonstrate").wait_for()
    return context, page, app.views[client_id]


def frames(page) -> list[int]:
    return page.evaluate("() => window.__frames")


def threshold(quiet: list[int]) -> int:
    """Changed pixels above which a frame counts as a change: twice the most the quiet period
    changed, and at least :data:`FLOOR`."""
    return max(FLOOR, 2 * max(quiet, default=0))


def settled(page, start: int, limit: int) -> list[int] | None:
    """The frames since ``start`` once the last :data:`SETTLED_FRAMES` changed no more than
    ``limit`` pixels each, after one that changed more (``None`` until then)."""
    seen = frames(page)[start:]
    big = [k for k, n in enumerate(seen) if n > limit]
    if not big or len(seen) - big[-1] <= SETTLED_FRAMES:
        return None
    return seen


def click_and_count(page, view, name: str, limit: int) -> list[int]:
    """Click ``name`` and return the changed-pixel counts of the frames above ``limit``
    drawn from the click until the canvas settles."""
    demo = view.session.demonstrate
    tick, shown = demo.world.tick, view.scene.shown
    start = len(frames(page))
    button(page, name).click()
    wait_for(lambda: demo.world.tick > tick and view.scene.shown > shown, 30,
             f"the tick of {name} sent to the page")
    counts = wait_for(lambda: settled(page, start, limit), 60,
                      f"the canvas to change and settle after {name}")
    return [n for n in counts if n > limit]


def test_each_click_changes_the_canvas_in_one_frame(app, browser):
    context, page, view = open_fixed_dpr(browser, app)
    try:
        dismiss_webgl_notice(page)
        wait_for(lambda: view.scene.shown > 0 and view.scene.shown_sizes, 30, "the world")
        page.evaluate(WATCH)
        wait_for(lambda: len(frames(page)) > 10, 30, "the first frames")
        # a first move, then a quiet period right after it (the software renderer's own
        # flicker after a move is at its worst then): what the threshold is made from
        click_and_count(page, view, FIRST, FLOOR)
        start = len(frames(page))
        wait_for(lambda: len(frames(page)) >= start + QUIET_FRAMES, 60, "a quiet period")
        quiet = frames(page)[start:start + QUIET_FRAMES]
        limit = threshold(quiet)
        per_click = {f"{k}: {name}": click_and_count(page, view, name, limit)
                     for k, name in enumerate(CLICKS, start=1)}
        pieces = {k: v for k, v in per_click.items() if len(v) != 1}
        assert not pieces, (f"frames changing more than {limit} pixels (the quiet period's "
                            f"most: {max(quiet)}), per click: {per_click}")
    finally:
        context.close()
