"""A soak of the server through real pages (docs/design.md §6): five browser tabs at once, each
giving 200 commands by key, then an upload that would take the server's memory.

The server runs in-process (as in ``test_app_browser.py``); its log (the ``app``, ``learch``,
``viser``, ``websockets`` and ``asyncio`` loggers, uncaught thread exceptions, and tracebacks
printed on the process's stderr, where viser reports a failed callback) must hold no error;
every demonstration on disk must be exactly the commands sent; the refused upload must not
grow the server's resident memory by 50 MB. The figures are printed (``pytest -s``).
"""

from __future__ import annotations

import logging
import random
import threading
import time
from pathlib import Path

import pytest
from app_stubs import endless_demonstration
from waiting import wait_for

from learch_app.gui import HOTKEYS
from learch_app.screenshots import button, open_page
from learch_app.server import App, AppSettings
from learch_app.trainer import TrainSettings
from learch.core.world import step, valid_commands
from learch.demos import files as demos_io

pytestmark = [pytest.mark.browser, pytest.mark.slow]

SCENARIO = "complex"
TABS = 5
COMMANDS = 200
"""Commands per tab, given in episodes of :data:`EPISODE` (each saved with Finish)."""
EPISODE = 50
TRAIN = TrainSettings(steps=(1, 5), initial_iter=4, iter_per_demo=1, batch=2)
LOGGERS = ("learch_app", "learch", "viser", "websockets", "asyncio")
MEMORY_MB = 50


class ServerLog(logging.Handler):
    """Every record at WARNING or above, or carrying a traceback, of :data:`LOGGERS`."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.records: list[logging.LogRecord] = []
        self.thread_errors: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)

    def problems(self) -> list[str]:
        return [f"{r.name}: {r.getMessage()}" for r in self.records
                if r.levelno >= logging.ERROR or r.exc_info] + self.thread_errors


@pytest.fixture(scope="module")
def server_log():
    log = ServerLog()
    loggers = [logging.getLogger(name) for name in LOGGERS]
    for logger in loggers:
        logger.addHandler(log)
    previous_hook = threading.excepthook

    def hook(args):
        log.thread_errors.append(f"{args.thread.name}: {args.exc_type.__name__}: "
                                 f"{args.exc_value}")
        previous_hook(args)

    threading.excepthook = hook
    yield log
    threading.excepthook = previous_hook
    for logger in loggers:
        logger.removeHandler(log)


@pytest.fixture(scope="module")
def app(browser, server_log, tmp_path_factory):
    data = tmp_path_factory.mktemp("data")
    app = App(AppSettings(data_dir=data, port=0, scenario=SCENARIO, train=TRAIN,
                          expert_demos=1)).start()
    yield app
    app.stop()


def walk(world, count: int, rng: random.Random) -> list[str]:
    """Up to ``count`` valid commands from ``world`` (fewer if the episode ends)."""
    commands = []
    while len(commands) < count and not world.over:
        command = rng.choice(valid_commands(world))
        world = step(world, command)
        commands.append(command)
    return commands


def press(page, commands: list[str]) -> None:
    for command in commands:
        key = HOTKEYS[command]
        page.keyboard.press("Space" if key == "space" else key.lower())


def human_files(app) -> list[Path]:
    """The human demonstrations on disk (names only: polled while the server works)."""
    return [p for p in demos_io.demonstration_files(app.state.demos_dir)
            if "-human-" in p.name]


def memory_kb() -> dict[str, int]:
    """Resident memory of this process (the server's), now and at its peak, in kB."""
    fields = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        name, _, value = line.partition(":")
        if name in ("VmRSS", "VmHWM"):
            fields[name] = int(value.split()[0])
    return fields


def test_five_tabs_give_200_commands_each(app, browser, server_log, capfd):
    started = time.monotonic()
    contexts = [browser.new_context(viewport={"width": 1400, "height": 1000})
                for _ in range(TABS)]
    try:
        tabs = [open_page(context, app, timeout=90) for context in contexts]  # five at once: slow
        rngs = [random.Random(seed) for seed in range(TABS)]
        sent: list[tuple[tuple[int, int], tuple[str, ...]]] = []
        given = [0] * TABS
        while min(given) < COMMANDS:
            plans = []
            for i, (page, view) in enumerate(tabs):
                demo = view.session.demonstrate
                commands = walk(demo.world, min(EPISODE, COMMANDS - given[i]), rngs[i])
                press(page, commands)
                plans.append((demo.start, commands))
                given[i] += len(commands)
            for (page, view), (start, commands) in zip(tabs, plans):
                demo = view.session.demonstrate
                wait_for(lambda: demo.commands == commands, 60, "every command of a tab")
                before = len(human_files(app))
                button(page, "Finish").click()
                wait_for(lambda: len(human_files(app)) == before + 1, 30, "the saved file")
                sent.append((start, tuple(commands)))
        on_disk = sorted((d.start, d.commands) for d in map(demos_io.load_demonstration,
                                                              human_files(app)))
        assert on_disk == sorted(sent)
        assert sum(given) == TABS * COMMANDS
    finally:
        for context in contexts:
            context.close()
    seconds = time.monotonic() - started
    printed = capfd.readouterr()
    problems = server_log.problems() + [
        line for line in (printed.out + printed.err).splitlines() if "Traceback" in line]
    with capfd.disabled():
        print(f"\nsoak: {TABS} tabs x {COMMANDS} commands = {sum(given)} commands, "
              f"{len(sent)} demonstrations, {seconds:.0f} s, {len(problems)} server "
              f"exceptions, memory {memory_kb()}")
    assert problems == []


def test_an_endless_upload_is_refused_without_memory(app, browser, server_log, tmp_path):
    content = endless_demonstration(app.state.scenario(SCENARIO), 20_000)
    count = len(app.state.entries())
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    try:
        page, view = open_page(context, app)
        wait_for(app.trainer.idle, 120, "training to settle")
        Path("/proc/self/clear_refs").write_text("5")  # the peak starts again from now
        before = memory_kb()
        with page.expect_file_chooser() as chooser:
            button(page, "Upload demonstration").click()
        chooser.value.set_files(files=[{"name": "endless.json", "mimeType": "application/json",
                                        "buffer": content}])
        page.get_by_text("more than the horizon").first.wait_for(timeout=30_000)
        page.get_by_text("Upload refused").first.wait_for(timeout=10_000)
        time.sleep(2)  # the trainer and the ticker had their chance to pick it up
        after = memory_kb()
    finally:
        context.close()
    assert len(app.state.entries()) == count and app.trainer.idle()
    grown_mb = (after["VmHWM"] - before["VmRSS"]) / 1024
    print(f"\nendless upload ({len(content)} bytes): refused, resident memory "
          f"{before['VmRSS'] / 1024:.0f} MB before, peak {after['VmHWM'] / 1024:.0f} MB, "
          f"{after['VmRSS'] / 1024:.0f} MB after ({grown_mb:+.1f} MB)")
    assert grown_mb < MEMORY_MB
    assert [p for p in server_log.problems()] == []
