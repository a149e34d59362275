"""In how many pieces one click's redraw reaches the canvas, in headless Chromium.

``python benchmarks/scene_pieces.py [--clicks 10]`` starts the app in-process (a temporary data
folder, one quick model), opens the page at 1280x800, and watches the scene's canvas at every
animation frame (viser draws with ``preserveDrawingBuffer``, so the page can read it): each
frame is drawn at half size into a 2-D canvas and compared with the frame before. Then it
presses ``Up`` or ``Right`` in turn and, for 1.5 s after each click, prints the frames whose
pixels changed and how many pixels each changed. A tick whose layers reach the browser as one
update changes the canvas in one frame; pictures repainted (the header, the goal arrow) are
decoded by the browser after the positions are applied, so they may land a frame or more
later. A first quiet period (no click) shows the changes with nothing sent: in SwiftShader
some frames differ by a few pixels with no message at all (a one-pixel column at the
perception window flickers for about a second after a move), so a count needs a threshold:
each click's line ends with the frames that changed more than twice the quiet period's most
(and at least 40 pixels), the count ``tests/test_app_browser_atomic.py`` asserts is 1, and
the time from the press (the page's ``pointerdown``) to the first and the last of them: the
last is when the click's redraw is whole on the canvas.

The page is opened with viser's ``?fixedDpr=1`` unless ``--adaptive-dpr``: on a slow machine
viser lowers the canvas's pixel ratio by itself (console: "[Performance] Setting DPR to
0.875"), which changes the whole world in one frame and settles over the next few: that was
the ~42,000-pixel "sub-pixel camera shift" seen in 2 of 6 clicks, no part of a tick. A
measurement, not a test: nothing here asserts.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

WATCH = """() => { window.__frames = []; window.__down = [];
  document.addEventListener('pointerdown', () => window.__down.push(performance.now()), true);
  const c = [...document.querySelectorAll('canvas')]
  .sort((a, b) => b.width * b.height - a.width * a.height)[0];
  const off = document.createElement('canvas');
  off.width = Math.ceil(c.width / 2); off.height = Math.ceil(c.height / 2);
  const ctx = off.getContext('2d', {willReadFrequently: true}); let prev = null;
  const loop = (t) => {
    ctx.drawImage(c, 0, 0, off.width, off.height);
    const d = new Uint32Array(ctx.getImageData(0, 0, off.width, off.height).data.buffer);
    let n = 0;
    if (prev) { for (let i = 0; i < d.length; i++) if (prev[i] !== d[i]) n++; }
    prev = d; window.__frames.push([t, n]); requestAnimationFrame(loop); };
  requestAnimationFrame(loop); }"""


FLOOR = 40
"""The least threshold, in pixels of the half-size canvas (a tick changes thousands)."""


def main(argv: list[str] | None = None) -> int:
    from playwright.sync_api import sync_playwright

    from learch_app.screenshots import (activity_button, button, dismiss_webgl_notice, launch,
                                        wait_for)
    from learch_app.server import App, AppSettings
    from learch_app.trainer import TrainSettings

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clicks", type=int, default=10)
    parser.add_argument("--adaptive-dpr", action="store_true",
                        help="leave viser's adaptive pixel ratio on (its default)")
    args = parser.parse_args(argv)
    train = TrainSettings(steps=(1,), initial_iter=2, iter_per_demo=1, batch=1)
    app = App(AppSettings(data_dir=Path(tempfile.mkdtemp(prefix="learch-pieces-")), port=0,
                          scenario="complex", train=train, expert_demos=1)).start()
    try:
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
            before = set(app.views)
            page.goto(app.url.rstrip("/") + ("/" if args.adaptive_dpr else "/?fixedDpr=1"))
            wait_for(lambda: set(app.views) - before, 30, "the page to connect")
            activity_button(page, "Demonstrate").wait_for()
            page.on("console", lambda m: print(f"browser: {m.text[:100]}")
                    if "[Performance]" in m.text else None)
            dismiss_webgl_notice(page)
            page.wait_for_timeout(3000)
            page.evaluate(WATCH)
            limit = FLOOR
            spans: list[float] = []
            for i in range(args.clicks + 1):
                page.wait_for_timeout(1500)
                start = page.evaluate("() => window.__frames.length")
                name = None if i == 0 else ("Up" if i % 2 else "Right")
                if name:
                    button(page, name).click()
                page.wait_for_timeout(1500)
                frames = page.evaluate("() => window.__frames")[start:]
                changed = [(round(t - frames[0][0]), n) for t, n in frames if n]
                if name is None:
                    limit = max(FLOOR, 2 * max((n for _, n in frames), default=0))
                above = [t for t, n in frames if n > limit]
                timing = ""
                if name and above:
                    down = page.evaluate("() => window.__down[window.__down.length - 1]")
                    first, last = above[0] - down, above[-1] - down
                    spans.append(last)
                    timing = f"; from the press: first {first:.0f} ms, last {last:.0f} ms"
                print(f"{name or 'no click'}: {len(frames)} frames, changed (ms, pixels): "
                      f"{changed}; frames above {limit} px: {len(above)}{timing}")
            if spans:
                spans.sort()
                print(f"press to the last frame above the threshold: p50 "
                      f"{spans[len(spans) // 2]:.0f} ms, max {spans[-1]:.0f} ms "
                      f"({len(spans)} clicks)")
            browser.close()
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
