"""End-to-end tests of the scene and the drafts in headless Chromium (docs/design.md §6): what the
worlds show, the plan toggle, stepping back and exports, the keys, drafts across reloads and
tabs, a scenario change during a recording. The set-up is tests/app_browser_setup.py's.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from waiting import wait_for
from learch_app import drafts
from learch_app.gui import PANEL_WIDTH
from learch_app.screenshots import button, open_page, select, shoot, show_activity


from app_browser_setup import ARTIFACTS, SCENARIO, app, context, models_ready, reload, saved

pytestmark = pytest.mark.browser


# ------------------------------------------------------------------------------ the scene


def canvas_pixels(page, path: Path):
    """The screenshot's canvas part (right of the panel), as an RGB array."""
    import numpy as np
    from PIL import Image

    from learch_app.gui import PANEL_WIDTH

    shoot(page, path)
    with Image.open(path) as image:
        pixels = np.asarray(image.convert("RGB"))
    return pixels[:, PANEL_WIDTH + 10:]


def count_colour(pixels, colour, tolerance=12) -> int:
    import numpy as np

    return int((np.abs(pixels.astype(int) - np.array(colour)).max(axis=2) <= tolerance).sum())


def changed_pixels(before, after) -> int:
    """How many pixels of two canvas shots differ (by more than antialiasing's noise)."""
    import numpy as np

    return int((np.abs(before.astype(int) - after.astype(int)).max(axis=2) > 40).sum())


def test_scene_holds_the_world_at_1920x1080(app, browser):
    from learch.render import image as render

    context = browser.new_context(viewport={"width": 1920, "height": 1080})
    try:
        page, view = open_page(context, app)
        scenario = view.session.demonstrate.view().scenario
        # the picture was drawn for this canvas: it fills most of its width or height
        wait_for(lambda: view.scene.canvas()[0] > 1200, 20, "the canvas size")
        wait_for(lambda: view.scene.shown_sizes, 20, "the picture")
        (width, height), = view.scene.shown_sizes
        canvas_w, canvas_h = view.scene.canvas()
        assert width > 0.8 * canvas_w or height > 0.8 * canvas_h
        layout = render.layout_for(scenario.width, scenario.height,
                                   (width - 0) // scenario.width)
        obstacles = int(scenario.obstacles.sum()) * layout.cell ** 2

        def drawn():
            pixels = canvas_pixels(page, ARTIFACTS / "scene-1920.png")
            return count_colour(pixels, render.OBSTACLE) > 0.5 * obstacles and \
                count_colour(pixels, render.ROBOT) > 0.5 * (0.36 * layout.cell) ** 2 * 3
        wait_for(drawn, 60, "the world in the scene (obstacles and robot pixels)")
    finally:
        context.close()


def test_plan_toggle_draws_and_hides_the_plan(app, context):
    from learch.render.overlays import PLAN_ROBOT

    models_ready(app)
    page, view = open_page(context, app)
    compare = view.session.compare
    show_activity(page, view, "Compare")
    wait_for(lambda: all(side.policy is not None for side in compare.sides), 30, "models")
    button(page, "Step").click()
    wait_for(lambda: all(len(s.worlds) == 2 for s in compare.sides), 10, "one step")
    shot = ARTIFACTS / "plan-on.png"
    # The plans' marks are small in the stacked layout at 1400x1000 (rings of a few pixels of
    # their colour, dashes, cost bars): the plans are there when some pixels of their colour
    # are, and gone when the toggle changes many pixels of the canvas and leaves fewer of it.
    wait_for(lambda: count_colour(canvas_pixels(page, shot), PLAN_ROBOT, 40) > 0, 60,
             "the plans in the scene")
    on = canvas_pixels(page, shot)
    page.get_by_label("Show plans", exact=True).uncheck()
    wait_for(lambda: not view.gui_plan.value, 10, "the toggle")
    shot = ARTIFACTS / "plan-off.png"
    wait_for(lambda: changed_pixels(on, canvas_pixels(page, shot)) > 100, 60, "the plans to go")
    off = canvas_pixels(page, shot)
    assert count_colour(off, PLAN_ROBOT, 40) < count_colour(on, PLAN_ROBOT, 40)
    page.get_by_label("Show plans", exact=True).check()
    wait_for(lambda: view.gui_plan.value, 10, "the toggle back")


def expected_scene(view):
    """The layers the scene should show now (drawn again from the episode)."""
    from learch_app.frames import arrange, compare_picture, render_marks

    picture = compare_picture(view.session.compare.view())
    cell, _ = arrange(picture, *view.scene.canvas())
    return tuple(render_marks(picture, cell, show_plan=view.gui_plan.value))


def test_step_back_returns_the_previous_tick_and_export_writes_each_tick(app, context):
    models_ready(app)
    page, view = open_page(context, app)
    compare = view.session.compare
    show_activity(page, view, "Compare")
    wait_for(lambda: all(side.policy is not None for side in compare.sides), 30, "models")
    for tick in range(1, 4):
        button(page, "Step").click()
        wait_for(lambda: compare.view().shown_index == tick, 10, f"tick {tick}")
    at_three = expected_scene(view)
    button(page, "Back").click()
    wait_for(lambda: compare.view().shown_index == 2, 10, "one tick back")
    worlds = [side.worlds[2] for side in compare.view().sides]
    assert [s.worlds[-1] for s in compare.view().shown] == worlds
    at_two = expected_scene(view)
    assert any(a != b for a, b in zip(at_two, at_three))
    wait_for(lambda: view.scene.shown_marks == at_two, 10, "the scene to show tick 2 again")
    page.get_by_text("Tick 2 of 3").first.wait_for(timeout=10_000)
    # the export has one frame per tick played (tick 0 to 3), whatever tick is shown
    import imageio.v3 as iio

    with page.expect_download(timeout=60_000) as download:
        button(page, "GIF").click()
    frames = iio.imread(download.value.path(), index=None, extension=".gif")
    assert frames.shape[0] == compare.view().last_index + 1 == 4


def test_keys_act_on_the_activity_shown_only(app, context):
    page, view = open_page(context, app)
    demo = view.session.demonstrate
    show_activity(page, view, "Compare")
    page.keyboard.press("i")
    page.get_by_text("not in Compare").first.wait_for(timeout=10_000)
    assert demo.commands == [] and all(len(s.commands) == 0 for s in view.session.compare.sides)
    show_activity(page, view, "Demonstrate")
    # after choosing from a list the list keeps the keyboard (viser): the page says to click
    # the world first, and then the keys drive
    assert "click the world first" in view.demonstrate.gui_keys_help.content
    select(page, "Start", "default")
    page.wait_for_timeout(300)
    page.mouse.click(PANEL_WIDTH + 300, 400)
    page.keyboard.press("i")
    wait_for(lambda: demo.commands == ["up"], 10, "the key on Demonstrate")
    button(page, "Discard").click()
    button(page, "Discard for good").click()
    wait_for(lambda: demo.commands == [], 10, "the discard")


def test_a_reload_resumes_the_draft(app, context):
    page, view = open_page(context, app)
    page.keyboard.press("i")
    page.keyboard.press("l")
    wait_for(lambda: view.session.demonstrate.commands == ["up", "right"], 10, "two keys")
    fresh = reload(page, app)
    assert fresh.session.demonstrate.commands == []
    button(page, "Resume draft").click()
    wait_for(lambda: fresh.session.demonstrate.commands == ["up", "right"], 10,
             "the draft to be resumed")
    button(page, "Discard").click()
    button(page, "Discard for good").click()
    wait_for(lambda: fresh.session.demonstrate.commands == [], 10, "the discard")


def test_a_draft_survives_a_key_after_reload_and_no_other_tab_sees_it(app, context):
    """Issue 18: record, reload, press a key: the draft is still offered and on disk; another
    tab of the browser is not offered it; Drop draft asks first."""
    page, view = open_page(context, app)
    tab = view.session.tab
    page.mouse.click(PANEL_WIDTH + 300, 400)
    for key in "ilil":
        page.keyboard.press(key)
    wait_for(lambda: len(view.session.demonstrate.commands) == 4, 10, "four keys")
    fresh = reload(page, app)
    assert fresh.session.tab == tab  # the page kept its tab id across the reload
    button(page, "Resume draft").wait_for()
    page.mouse.click(PANEL_WIDTH + 300, 400)
    page.keyboard.press("i")
    wait_for(lambda: fresh.session.demonstrate.commands == ["up"], 10, "the key")
    store = fresh.session.demonstrate.drafts
    # The key's draft is written after the command is played (under the episode's lock).
    wait_for(lambda: sorted(len(drafts.read_draft(p).commands) for p in store.paths())
             == [1, 4], 10, "the new draft beside the offered one")
    assert len(fresh.session.demonstrate.view().draft.commands) == 4
    other_page, other = open_page(context, app)  # another tab of the same browser
    assert other.session.tab != tab and other.session.demonstrate.view().draft is None
    assert not button(other_page, "Resume draft").is_visible()
    other_page.close()
    button(page, "Drop draft").click()
    button(page, "Cancel").click()
    assert len(store.paths()) == 2
    button(page, "Resume draft").click()
    wait_for(lambda: len(fresh.session.demonstrate.commands) == 4, 10, "the resume")
    button(page, "Drop draft").click()  # now the 1-command recording is the draft offered
    button(page, "Drop for good").click()
    wait_for(lambda: len(store.paths()) == 1, 10, "the drop")
    button(page, "Discard").click()
    button(page, "Discard for good").click()
    wait_for(lambda: store.paths() == [], 10, "the discard")


def test_a_scenario_change_during_a_recording_asks_first(app, context):
    page, view = open_page(context, app)
    demo = view.session.demonstrate
    page.mouse.click(PANEL_WIDTH + 300, 400)
    for key in "ikik":
        page.keyboard.press(key)
    wait_for(lambda: len(demo.commands) == 4, 10, "four keys")
    select(page, "Scenario", "trap")
    button(page, "Cancel").click()
    wait_for(lambda: view.demonstrate.gui_scenario.value == SCENARIO, 10, "the dropdown back")
    assert len(demo.commands) == 4 and demo.view().scenario.name == SCENARIO
    select(page, "Scenario", "trap")
    button(page, "Change Scenario, keep the draft").click()
    wait_for(lambda: demo.view().scenario.name == "trap", 10, "the scenario change")
    assert demo.commands == [] and len(demo.view().draft.commands) == 4
    button(page, "Resume draft").click()
    wait_for(lambda: len(demo.commands) == 4, 10, "the resume")
    assert demo.view().scenario.name == SCENARIO
    button(page, "Discard").click()
    button(page, "Discard for good").click()
    wait_for(lambda: demo.commands == [] and demo.drafts.paths() == [], 10, "the discard")
    starts = demo.scenario.starts  # Start offers the scenario's listed starts
    select(page, "Start", f"start 3 ({starts[2][0]}, {starts[2][1]})")
    wait_for(lambda: demo.view().start == starts[2], 10, "the listed start")
    select(page, "Start", "default")
    wait_for(lambda: demo.view().start == starts[0], 10, "the default start")
    for name, episode in (("Compare", view.session.compare), ("Correct", view.session.correct)):
        show_activity(page, view, name)  # so do Compare's and Correct's
        select(page, "Start", f"start 2 ({starts[1][0]}, {starts[1][1]})")
        wait_for(lambda: episode.start == starts[1], 10, f"{name}'s listed start")
    show_activity(page, view, "Demonstrate")


def test_watch_a_saved_demonstration_on_the_timeline(app, context):
    page, view = open_page(context, app)
    demo = view.session.demonstrate
    name = view.saved.gui_pick.value
    button(page, "Watch the saved file picked").click()
    wait_for(lambda: demo.view().watching is not None, 10, "watching")
    assert demo.view().watching.name == name and demo.view().watching.shown_index == 0
    button(page, "Step").click()
    wait_for(lambda: demo.view().watching.shown_index == 1, 10, "one tick forward")
    button(page, "Step").click()
    wait_for(lambda: demo.view().watching.shown_index == 2, 10, "two ticks forward")
    button(page, "Back").click()
    wait_for(lambda: demo.view().watching.shown_index == 1, 10, "one tick back")
    saved_worlds = demo.view().watching.worlds
    wait_for(lambda: view.scene.shown and "Watching" in view.demonstrate.gui_status.content,
             10, "the status")
    assert saved_worlds[1].tick == 1
    button(page, "Back to recording").click()
    wait_for(lambda: demo.view().watching is None, 10, "back to recording")
