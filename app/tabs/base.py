"""What the tabs of one browser page share: the input thread, refusals as notifications,
atomic redraws (DESIGN §6).

viser runs plain callbacks in a thread pool, so two quick presses (a click, then a key) could
run in either order and record the commands swapped. :meth:`Page.ordered` wraps a handler in
a coroutine, which viser runs on its event loop in message order: it only queues the event,
and the page's own input thread runs the handlers one by one.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
from typing import Callable, Iterator

import viser

from app.errors import AppError, UploadError
from app.session import Session
from app.text import command_label
from learch.core.errors import UserError
from learch.core.world import COMMANDS

logger = logging.getLogger(__name__)


class Page:
    """One browser tab's client and session, and the helpers every tab module uses."""

    def __init__(self, client: viser.ClientHandle, session: Session):
        self.client = client
        self.session = session
        self.state = session.state
        self._draw_lock = threading.Lock()
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._worker = threading.Thread(target=self._work, daemon=True,
                                        name=f"learch-input-{client.client_id}")
        self._worker.start()

    def ordered(self, handler: Callable) -> Callable:
        """Run ``handler`` on this page's input thread, in the order the events arrived."""

        async def enqueue(event) -> None:
            self._inbox.put((handler, event))

        return enqueue

    def _work(self) -> None:
        while True:
            item = self._inbox.get()
            if item is None:
                return
            handler, event = item
            try:
                handler(event)
            except Exception:  # one failed action must not stop this page's later ones
                logger.exception("client %s: an input handler failed", self.client.client_id)

    def close(self) -> None:
        """The page has gone: stop its input thread once the queued events have run."""
        self._inbox.put(None)

    def attempt(self, action: Callable, *args):
        """Run a session action; a refused one becomes a notification (nothing changed)."""
        try:
            return action(*args)
        except AppError as error:
            title = "Upload refused" if isinstance(error, UploadError) else "Refused"
            self.notify(title, str(error), color="red")
        except UserError as error:  # a user mistake caught by the library, e.g. a bad start
            self.notify("Refused", str(error), color="red")
        return None

    def notify(self, title: str, body: str, color: str = "blue") -> None:
        self.client.add_notification(title, body, color=color, auto_close_seconds=6)

    @contextlib.contextmanager
    def drawing(self) -> Iterator[None]:
        """One redraw: its handle updates reach the browser together."""
        with self._draw_lock, self.client.atomic():
            yield


def set_options(dropdown, options: tuple[str, ...]) -> None:
    """Give a dropdown new options, keeping its value if still offered."""
    if tuple(dropdown.options) == options:
        return
    value = dropdown.value
    dropdown.options = options
    if value in options:
        dropdown.value = value


def command_buttons(gui, label: str, commands: tuple[str, ...]):
    """A row of command buttons (``Up``, ``Left``, ...): the option clicked is the command's
    value, read back by :func:`clicked_command`."""
    return gui.add_button_group(label, [command_label(c) for c in commands])


def show_commands(group, commands: tuple[str, ...]) -> None:
    """Offer the commands of the scenario in play (the 3x8 world has no ``down``)."""
    labels = tuple(command_label(c) for c in commands)
    if tuple(group.options) != labels:
        group.options = labels


def clicked_command(event: viser.GuiEvent) -> str:
    """The command of the button clicked in a :func:`command_buttons` row."""
    return _COMMAND_OF_LABEL[event.target.value]


_COMMAND_OF_LABEL = {command_label(c): c for c in COMMANDS}
