"""The one way tests wait: poll a condition until it holds or a generous timeout passes.

The timeout is a liveness guard, never what a test measures (no timed assertions: speed
figures belong in ``learch-nav bench``); a wait that ends names what it waited for.
"""

from __future__ import annotations

import subprocess
import threading
import time
from typing import Callable, TypeVar

T = TypeVar("T")


def wait_for(predicate: Callable[[], T], timeout: float = 30.0, what: str = "the condition",
             every: float = 0.02) -> T:
    """Call ``predicate`` every ``every`` seconds until it returns something truthy, and
    return that; :class:`AssertionError` naming ``what`` once ``timeout`` seconds pass."""
    deadline = time.monotonic() + timeout
    while not (value := predicate()):
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(every)
    return value


def served_url(process: subprocess.Popen, timeout: float = 60.0) -> tuple[str, list[str]]:
    """The address ``learch-nav serve`` prints (``learch-nav: open <url>``) and the lines it
    printed until then; :class:`AssertionError` with its output if it stops before."""
    lines: list[str] = []

    def read() -> None:
        for line in process.stdout:
            lines.append(line)
            if line.startswith("learch-nav: open "):
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    wait_for(lambda: not reader.is_alive(), timeout, "serve to print its address")
    urls = [line.split()[2] for line in lines if line.startswith("learch-nav: open ")]
    assert urls, "serve printed no address: " + "".join(lines) + process.stderr.read()
    return urls[0], lines
