"""Click-to-redraw latency of the app in headless Chromium, trainer idle and busy.

``python benchmarks/browser_latency.py [--clicks 50] [--json]`` starts the app in-process on a
free port (a temporary data folder, the default settings), waits for the first models, then
clicks the Demonstrate tab's command buttons (``Up``/``Down`` in turn) and times each click until
the page has redrawn: the server has sent the new world to the scene (``WorldScene.shown``
grows) and the browser has drawn two animation frames after it. Measured twice: with the
trainer idle, and while it trains (``Train more`` with a large budget). Prints p50/p95/max in
milliseconds of three spans:

* ``total``: from the page's ``pointerdown`` of the click to the browser's second animation
  frame after the redraw was sent (both read on the browser's clock): what a person waits;
* ``server``: from the new tick to the redraw sent (drawing the layers, encoding the few
  pictures that changed);
* ``driver``: from the benchmark's call of Playwright's ``click`` to the same second frame. It
  adds Playwright's own checks before the click (the button is visible and stable, which takes
  animation frames), so it grows with the frame time of the software renderer; earlier
  versions of this benchmark reported it as ``total``.

Headless Chromium draws WebGL in software (SwiftShader), about 20 frames per second at this
size: a browser with a GPU redraws faster. A measurement, not a test: nothing here asserts.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TWO_FRAMES = ("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame("
              "() => r(performance.now()))))")
"""Resolves with the browser's clock at its second animation frame from now."""
RECORD_CLICKS = ("() => { window.__clickTimes = []; document.addEventListener('pointerdown', "
                 "() => window.__clickTimes.push(performance.now()), true); }")
LAST_CLICK = "() => window.__clickTimes[window.__clickTimes.length - 1]"


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def poll(predicate, timeout: float = 30.0) -> float:
    """Wait (polling every millisecond) until ``predicate()``; the time it became true."""
    deadline = time.perf_counter() + timeout
    while not predicate():
        if time.perf_counter() > deadline:
            raise TimeoutError("the page did not redraw")
        time.sleep(0.001)
    return time.perf_counter()


def time_clicks(page, view, clicks: int) -> dict[str, list[float]]:
    """Per click, in milliseconds: ``total``, ``server`` and ``driver`` (see the module
    docstring)."""
    from learch_app.screenshots import button

    demo = view.session.demonstrate
    page.evaluate(RECORD_CLICKS)
    times: dict[str, list[float]] = {"total": [], "server": [], "driver": []}
    for i in range(clicks):
        command = "Up" if i % 2 == 0 else "Down"
        before_tick, before_shown = demo.world.tick, view.scene.shown
        start = time.perf_counter()
        button(page, command).click(no_wait_after=True)
        ticked = poll(lambda: demo.world.tick > before_tick)
        sent = poll(lambda: view.scene.shown > before_shown)
        drawn = page.evaluate(TWO_FRAMES)
        times["driver"].append((time.perf_counter() - start) * 1000)
        times["total"].append(drawn - page.evaluate(LAST_CLICK))
        times["server"].append((sent - ticked) * 1000)
        page.wait_for_timeout(60)  # viser throttles button messages (50 ms)
    return times


def summary(times: dict[str, list[float]]) -> dict:
    out = {"clicks": len(times["total"])}
    for name, values in times.items():
        out[name] = {"p50_ms": round(statistics.median(values), 1),
                     "p95_ms": round(percentile(values, 0.95), 1),
                     "max_ms": round(max(values), 1)}
    return out


def run(clicks: int, width: int, height: int) -> dict:
    from playwright.sync_api import sync_playwright

    from learch_app.screenshots import launch, open_page, wait_for
    from learch_app.server import App, AppSettings

    data = Path(tempfile.mkdtemp(prefix="learch-nav-latency-"))
    app = App(AppSettings(data_dir=data, port=0)).start()
    trainer, scenario = app.trainer, app.settings.scenario
    try:
        wait_for(lambda: trainer.snapshot(scenario, 1) and trainer.snapshot(scenario, 5), 300,
                 "the first models")
        wait_for(trainer.idle, 600, "training to settle")
        with sync_playwright() as playwright:
            browser = launch(playwright)
            context = browser.new_context(viewport={"width": width, "height": height})
            page, view = open_page(context, app)
            page.wait_for_timeout(1500)
            idle = time_clicks(page, view, clicks)
            view.session.demonstrate.discard()
            trainer.train_more(scenario, 100_000)
            wait_for(lambda: not trainer.idle(), 30, "the trainer to start")
            busy = time_clicks(page, view, clicks)
            trainer.set_paused(True)
            browser.close()
    finally:
        app.stop()
    return {"viewport": f"{width}x{height}", "idle": summary(idle), "busy": summary(busy)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clicks", type=int, default=50)
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=800)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    result = run(args.clicks, args.width, args.height)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for phase in ("idle", "busy"):
            r = result[phase]
            for part in ("total", "server", "driver"):
                t = r[part]
                print(f"trainer {phase}, {part}: {r['clicks']} clicks, p50 {t['p50_ms']} ms, "
                      f"p95 {t['p95_ms']} ms, max {t['max_ms']} ms ({result['viewport']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
