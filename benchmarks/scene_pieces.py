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
some frames differ by a few to a few hundred pixels with no message at all, so a count needs
a threshold. A measurement, not a test: nothing here asserts.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

WATCH = """() => { window.__frames = []; const c = [...document.querySelectorAll('canvas')]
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


def main(argv: list[str] | None = None) -> int:
    from playwright.sync_api import sync_playwright

    from learch_app.screenshots import button, dismiss_webgl_notice, launch, open_page
    from learch_app.server import App, AppSettings
    from learch_app.trainer import TrainSettings

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clicks", type=int, default=10)
    args = parser.parse_args(argv)
    train = TrainSettings(steps=(1,), initial_iter=2, iter_per_demo=1, batch=1)
    app = App(AppSettings(data_dir=Path(tempfile.mkdtemp(prefix="learch-pieces-")), port=0,
                          scenario="complex", train=train, expert_demos=1)).start()
    try:
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page, _ = open_page(browser.new_context(viewport={"width": 1280, "height": 800}),
                                app)
            dismiss_webgl_notice(page)
            page.wait_for_timeout(3000)
            page.evaluate(WATCH)
            for i in range(args.clicks + 1):
                page.wait_for_timeout(1500)
                start = page.evaluate("() => window.__frames.length")
                name = None if i == 0 else ("Up" if i % 2 else "Right")
                if name:
                    button(page, name).click()
                page.wait_for_timeout(1500)
                frames = page.evaluate("() => window.__frames")[start:]
                changed = [(round(t - frames[0][0]), n) for t, n in frames if n]
                print(f"{name or 'no click'}: {len(frames)} frames, changed (ms, pixels): "
                      f"{changed}")
            browser.close()
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
