"""Screenshots of the four tabs for the docs, taken in headless Chromium (and browser helpers).

``python -m learch_app.screenshots --out docs/screenshots`` starts the app on a temporary data folder,
lets it seed and train, drives each activity as a person would, and saves the whole window
(panel and scene) at 1280x800: ``demonstrate.png``, ``train.png``, ``compare.png`` and
``correct.png``, and ``train-1920.png`` and ``compare-1920.png`` at 1920x1080. It needs
Debian's ``/usr/bin/chromium`` and the ``playwright`` package (never ``playwright install``). The helpers here are shared with
``tests/test_app_browser.py``.
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time
from pathlib import Path
from typing import Callable

CHROMIUM = "/usr/bin/chromium"
LAUNCH_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
VIEWPORT = {"width": 1280, "height": 800}
WIDE = {"width": 1920, "height": 1080}


def browser_missing() -> str | None:
    """Why the browser tests cannot run here, or ``None`` if they can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is not installed"
    if not Path(CHROMIUM).exists():
        return f"no Chromium at {CHROMIUM} (apt-get install chromium)"
    return None


def launch(playwright):
    return playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)


def wait_for(predicate: Callable[[], object], timeout: float = 30.0, what: str = "condition"):
    """Poll ``predicate`` on the Python side until it is truthy; return its value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(0.05)


def open_page(context, app, timeout: float = 30.0):
    """A new page on the app, once its client has connected: ``(page, view)``."""
    before = set(app.views)
    page = context.new_page()
    page.goto(app.url)
    (client_id,) = wait_for(lambda: tuple(set(app.views) - before)[:1], timeout,
                            "the page to connect")  # a tuple: client ids start at 0
    view = app.views[client_id]
    activity_button(page, "Demonstrate").wait_for()
    return page, view


def activity_button(page, name: str):
    """The button of an activity in the row at the top of the panel (``● Name`` when shown)."""
    from learch_app.gui import SHOWN

    return page.get_by_role("button", name=re.compile(f"^({re.escape(SHOWN)})?{name}$"))


def show_activity(page, view, name: str, timeout: float = 10.0) -> None:
    """Click an activity's button and wait until the page shows it: the session, then the
    browser (its button marked shown, sent with the folders' visibility in one update)."""
    from learch_app.gui import SHOWN

    activity_button(page, name).click()
    wait_for(lambda: str(view.session.visible) == name, timeout, f"the {name} activity")
    page.get_by_role("button", name=f"{SHOWN}{name}", exact=True).wait_for(
        timeout=timeout * 1000)


def select(page, label: str, option: str) -> None:
    """Choose ``option`` in the visible dropdown labelled ``label``.

    Tries three times: right after an activity switch the browser may still be redrawing the
    panel, and a click can land before the list is there.
    """
    for attempt in range(3):
        page.get_by_label(label, exact=True).click()
        choice = page.get_by_role("option", name=option, exact=True)
        try:
            choice.click(timeout=10_000)
            return
        except Exception:  # noqa: BLE001 - playwright's timeout; retried, then raised
            if attempt == 2:
                raise
            page.keyboard.press("Escape")
            page.wait_for_timeout(500)


def button(page, name: str):
    return page.get_by_role("button", name=name, exact=True)


def shoot(page, path: Path, width: int | None = None) -> Path:
    """A PNG of the page (clipped to the control panel when ``width`` is given)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if width is None:
        page.screenshot(path=str(path))
    else:
        size = page.viewport_size
        page.screenshot(path=str(path), clip={"x": 0, "y": 0, "width": width,
                                              "height": size["height"]})
    return path


def dismiss_webgl_notice(page) -> None:
    """Close the browser's "Software WebGL rendering detected" notification, if shown."""
    notice = page.locator(".mantine-Notifications-notification").filter(
        has_text="Software WebGL")
    try:
        notice.first.wait_for(timeout=3000)
        notice.first.locator("button").first.click()
    except Exception:  # noqa: BLE001 - not shown (a browser with a GPU): nothing to close
        return


def _compare(page, view, out: Path, name: str) -> Path:
    show_activity(page, view, "Compare")
    compare = view.session.compare
    compare.set_speed(30)
    button(page, "Play").click()
    wait_for(lambda: compare.over or compare.sides[0].worlds[-1].tick >= 40, 60, "the replay")
    if not compare.over:
        button(page, "Pause").click()
    wait_for(lambda: compare.play.value == "paused", 60, "the pause")  # a loaded machine
    page.wait_for_timeout(1200)
    return shoot(page, out / name)


def _correct(page, view, out: Path, timeout: float) -> Path:
    from learch_app.episodes.correct import CorrectPhase
    from learch.core.world import valid_commands

    show_activity(page, view, "Correct")
    correct = view.session.correct
    for _ in range(4):
        button(page, "Step model").click()
        page.wait_for_timeout(120)
    wait_for(lambda: len(correct.commands) == 4, 10, "four model ticks")
    button(page, "Take over").click()
    wait_for(lambda: correct.phase is CorrectPhase.TAKEN_OVER, 10, "take-over")
    other = next(c for c in valid_commands(correct.world) if c != correct.before)
    button(page, other.capitalize()).click()
    wait_for(lambda: len(correct.commands) == 5, 10, "the correction")
    button(page, "Hand back").click()
    wait_for(lambda: correct.phase is CorrectPhase.RETRAINED, timeout, "retraining")
    page.wait_for_timeout(1200)
    return shoot(page, out / "correct.png")


def take(out: Path, timeout: float = 180.0) -> list[Path]:
    from playwright.sync_api import sync_playwright

    from learch_app.server import App, AppSettings

    data = Path(tempfile.mkdtemp(prefix="learch-nav-shots-"))
    app = App(AppSettings(data_dir=data, port=0)).start()
    trainer = app.trainer
    scenario = app.settings.scenario
    shots = []
    try:
        wait_for(lambda: trainer.snapshot(scenario, 1) and trainer.snapshot(scenario, 5)
                 and trainer.baseline(scenario), timeout, "the first models")
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page, view = open_page(browser.new_context(viewport=VIEWPORT), app)
            dismiss_webgl_notice(page)
            for key in "iiilll":
                page.keyboard.press(key)
            wait_for(lambda: view.session.demonstrate.world.tick == 6, 10, "six ticks")
            page.wait_for_timeout(1200)
            shots.append(shoot(page, out / "demonstrate.png"))
            show_activity(page, view, "Train")
            wait_for(trainer.idle, timeout, "training to settle")
            page.wait_for_timeout(1500)
            shots.append(shoot(page, out / "train.png"))
            shots.append(_compare(page, view, out, "compare.png"))
            shots.append(_correct(page, view, out, timeout))
            page, view = open_page(browser.new_context(viewport=WIDE), app)
            dismiss_webgl_notice(page)
            show_activity(page, view, "Train")
            page.wait_for_timeout(1500)
            shots.append(shoot(page, out / "train-1920.png"))
            shots.append(_compare(page, view, out, "compare-1920.png"))
            browser.close()
    finally:
        app.stop()
    return shots


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/screenshots", type=Path)
    args = parser.parse_args(argv)
    missing = browser_missing()
    if missing:
        parser.exit(2, f"learch_app.screenshots: {missing}\n")
    for path in take(args.out):
        print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
