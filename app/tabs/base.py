"""What the tabs of one browser page share: the input thread, refusals as notifications,
atomic redraws (docs/design.md §6).

viser runs plain callbacks in a thread pool, so two quick presses (a click, then a key) could
run in either order and record the commands swapped. :meth:`Page.ordered` wraps a handler in
a coroutine, which viser runs on its event loop in message order: it only queues the event,
and the page's own input thread runs the handlers one by one.

Three threads change a page's handles: its input thread, the server's replay ticker (replays,
the trainer's progress) and viser's connect callback. Every change goes through the page's
one GUI lock (:meth:`Page.drawing`, :meth:`Page.notify`, :meth:`Page.download`), so two
redraws never interleave. Every failure reaches the page: a refusal as a red notification,
anything unexpected also as ``logger.exception`` in the server's log.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
from types import MappingProxyType
from typing import Callable, Generic, Iterator, Mapping, Sequence, TypeVar

import viser

from learch_app.errors import AppError, UploadError
from learch_app.frames import plans_panel
from learch_app.session import Session
from learch_app.text import command_label
from learch.core.errors import UserError
from learch.core.world import COMMANDS

logger = logging.getLogger(__name__)
T = TypeVar("T")

NOTICE_CHARS = 400
"""A notification's body is cut to this length (an error quoting a huge value froze a tab)."""
NOTICES_KEPT = 16
"""Notifications remembered to be replaced when shown again (older ones just close)."""
UNEXPECTED = "Something went wrong ({kind}); nothing more was done. The server's log has " \
             "the details."


class Page:
    """One browser tab's client and session, and the helpers every tab module uses."""

    def __init__(self, client: viser.ClientHandle, session: Session):
        self.client = client
        self.session = session
        self.state = session.state
        self._gui_lock = threading.RLock()
        """Held for every change of this page's handles (see the module docstring)."""
        self._notices: dict = {}
        """The notifications shown, by (title, body, colour), oldest first."""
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
            except Exception as error:  # one failed action must not stop this page's later ones
                logger.exception("client %s: an input handler failed", self.client.client_id)
                self._tell_failure("Failed", error)

    def close(self) -> None:
        """The page has gone: stop its input thread once the queued events have run."""
        self._inbox.put(None)

    def attempt(self, action: Callable, *args, title: str | None = None):
        """Run a session action; a refused one becomes a notification (nothing changed), an
        unexpected failure a notification and ``logger.exception``. ``title``: the
        notification's title (default ``Upload refused`` or ``Refused``, by the error)."""
        try:
            return action(*args)
        except AppError as error:
            default = "Upload refused" if isinstance(error, UploadError) else "Refused"
            self.notify(title or default, str(error), color="red")
        except UserError as error:  # a user mistake caught by the library, e.g. a bad start
            self.notify(title or "Refused", str(error), color="red")
        except Exception as error:
            logger.exception("client %s: %s failed", self.client.client_id,
                             getattr(action, "__qualname__", repr(action)))
            self._tell_failure(title or "Failed", error)
        return None

    def _tell_failure(self, title: str, error: Exception) -> None:
        try:
            self.notify(title, UNEXPECTED.format(kind=type(error).__name__), color="red")
        except Exception:  # the page itself is broken (e.g. gone): the log has the error
            logger.debug("client %s: the failure could not be shown", self.client.client_id,
                         exc_info=True)

    def notify(self, title: str, body: str, color: str = "blue") -> None:
        """Show a notification; the same one shown again replaces the earlier one (four
        refused keys make one notice, not a stack of four)."""
        if len(body) > NOTICE_CHARS:
            body = body[:NOTICE_CHARS - 1] + "…"
        key = (title, body, color)
        with self._gui_lock:
            earlier = self._notices.pop(key, None)
            if earlier is not None:
                earlier.remove()
            handle = self.client.add_notification(title, body, color=color,
                                                  auto_close_seconds=6)
            if handle is not None:
                self._notices[key] = handle
                while len(self._notices) > NOTICES_KEPT:
                    self._notices.pop(next(iter(self._notices)))

    def progress(self, title: str, body: str) -> "Progress":
        """A notification that stays (a spinner) until closed, its body updated as work goes
        on (an export drawing its frames)."""
        with self._gui_lock:
            handle = self.client.add_notification(title, body, loading=True,
                                                  with_close_button=False)
        return Progress(self._gui_lock, handle)

    def download(self, name: str, data: bytes) -> None:
        """Send a file to this page's browser, saved at once."""
        with self._gui_lock:
            self.client.send_file_download(name, data, save_immediately=True)

    @contextlib.contextmanager
    def drawing(self) -> Iterator[None]:
        """One redraw: its handle updates reach the browser together, and no other change of
        this page's handles runs meanwhile."""
        with self._gui_lock, self.client.atomic():
            yield


class Progress:
    """The handle of :meth:`Page.progress`."""

    def __init__(self, gui_lock, handle):
        self._gui_lock, self._handle = gui_lock, handle

    def say(self, body: str) -> None:
        with self._gui_lock:
            self._handle.body = body

    def close(self) -> None:
        with self._gui_lock:
            self._handle.remove()


def set_options(dropdown, options: tuple[str, ...], *current: str) -> None:
    """Give a dropdown new options, keeping its value if still offered; the ``current``
    choices of the episode stay offered (:func:`offering`)."""
    options = offering(options, *current)
    if tuple(dropdown.options) == options:
        return
    value = dropdown.value
    dropdown.options = options
    if value in options:
        dropdown.value = value


def offering(options, *current: str) -> tuple[str, ...]:
    """``options`` and, after them, any of the ``current`` choices they lack (a policy whose
    model is not trained, or no longer: the page keeps showing what the episode holds)."""
    options = tuple(options)
    return options + tuple(c for c in dict.fromkeys(current) if c not in options)


class ButtonRow(Generic[T]):
    """Buttons side by side (a viser button group), each bound to a value when the row is
    built: the action it runs, or the command it gives.

    viser reports a click in a button group by the clicked option's label only. The row keeps
    the value of every button it may show (fixed when built, so safe to read from any thread)
    and hands the value to its click handler: no callback compares label text.
    """

    def __init__(self, gui, label: str, buttons: Mapping[str, T],
                 shown: Sequence[str] | None = None):
        self._values: Mapping[str, T] = MappingProxyType(dict(buttons))
        self.handle = gui.add_button_group(label, self._labels(shown or tuple(buttons)))

    def _labels(self, shown: Sequence[str]) -> tuple[str, ...]:
        unknown = [label for label in shown if label not in self._values]
        if unknown:
            raise ValueError(f"buttons {unknown} are not in this row")
        return tuple(shown)

    def show(self, shown: Sequence[str]) -> None:
        """Show these buttons (of those the row was built with), in this order."""
        labels = self._labels(shown)
        if tuple(self.handle.options) != labels:
            self.handle.options = labels

    def on_click(self, page: Page, handler: Callable[[T], None]) -> None:
        """Call ``handler(value of the button clicked)`` on the page's input thread."""

        @self.handle.on_click
        @page.ordered
        def _(event: viser.GuiEvent) -> None:
            handler(self._values[event.target.value])


def command_row(gui, label: str) -> ButtonRow[str]:
    """A row of command buttons (``Up``, ``Left``, ...), each giving its command."""
    return ButtonRow(gui, label, {command_label(c): c for c in COMMANDS})


def show_commands(row: ButtonRow[str], commands: Sequence[str]) -> None:
    """Offer the commands of the scenario in play (the 3x8 world has no ``down``)."""
    row.show([command_label(c) for c in commands])


def wire_scenario_and_start(page: "Page", episode, gui_scenario, gui_start,
                            draw: Callable[[], None]) -> None:
    """The Scenario and Start dropdowns of a paced episode (Compare, Correct): each change goes
    to the episode's setter on the tab's ordered input thread, then the tab redraws."""
    from learch_app.episodes.common import StartMode

    @gui_scenario.on_update
    @page.ordered
    def _(event) -> None:
        if event.client is not None:
            page.attempt(episode.set_scenario, gui_scenario.value)
            draw()

    @gui_start.on_update
    @page.ordered
    def _(event) -> None:
        if event.client is not None:
            view, value = episode.view(), gui_start.value
            listed = start_options(view)
            if value in {m.value for m in StartMode}:
                page.attempt(episode.set_start_mode, StartMode(value))
            elif value in listed:
                page.attempt(episode.set_listed_start, listed.index(value) - len(StartMode) + 1)
            draw()


class ActivityTab:
    """One activity of the page (docs/design.md §6): its panel, its worlds, its picture.

    The page (:class:`learch_app.gui.ClientView`) builds every class of
    :data:`learch_app.tabs.ACTIVITIES`, in that order, each in a folder of its own titled
    :attr:`label` and a button in the row of activities, and then only calls the methods
    below. A new activity is a module with one subclass, and one line in that list; an episode
    of its own (viser-free, in :mod:`learch_app.episodes`) is made and registered with the
    session by the subclass (:meth:`learch_app.session.Session.pace`, ``drive_keys``).
    """

    label: str = ""
    """The activity's name: its button, its folder, what :attr:`Session.visible` holds."""
    on_picture: Callable[[], None] = staticmethod(lambda: None)
    """Set by the page: called after each redraw (the scene shows the picture if shown)."""

    @classmethod
    def build(cls, page: Page, section, built: Mapping[str, "ActivityTab"]) -> "ActivityTab":
        """Make the activity's handles inside ``section`` (``built``: the activities made
        before it, by label)."""
        return cls(page, section)

    def draw(self) -> None:
        """Redraw the panel from the episode's frozen view, then call :attr:`on_picture`."""
        raise NotImplementedError

    def picture(self):
        """The worlds the scene shows for this activity
        (:class:`learch_app.frames.Picture`), or ``None`` to show the first activity's."""
        return None

    def after_key(self) -> None:
        """The keys drove this activity's episode (:meth:`Session.key_command`)."""
        self.draw()

    def models_changed(self) -> bool:
        """The trainer published (a model, a status): update what depends on it; whether the
        activity needs a redraw besides."""
        return False

    def tick(self, changed: bool) -> None:
        """The server's ticker: ``changed``, whether the activity's paced episode or its
        models changed since the last tick."""
        if changed:
            self.draw()


def start_options(view) -> list[str]:
    """The Start dropdown of a view (any with ``scenario``): ``default``, ``random``, then the
    scenario's other listed starts."""
    from learch_app.episodes.common import StartMode
    from learch_app.text import listed_start

    return [m.value for m in StartMode] + [
        listed_start(i, p) for i, p in enumerate(view.scenario.starts) if i > 0]


def start_value(view) -> str:
    """What the Start dropdown shows for a view (with ``start_mode`` and ``listed_start``)."""
    from learch_app.text import listed_start

    if view.listed_start:
        return listed_start(view.listed_start, view.scenario.starts[view.listed_start])
    return view.start_mode.value


def show_start(gui_start, view) -> None:
    """The Start dropdown redrawn: the scenario's starts offered, the view's chosen."""
    set_options(gui_start, tuple(start_options(view)))
    gui_start.value = start_value(view)


def show_costs(page: Page, handle, picture) -> None:
    """The panel lists the plans shown and their first commands' costs (the scene's labels
    were 7 pixels over the robot: issue 18, item 4)."""
    costs = plans_panel(picture)
    if costs != handle.content:
        with page.drawing():
            handle.content = costs
