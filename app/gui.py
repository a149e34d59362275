"""The page of one browser tab: the worlds in viser's 3-D scene, the controls of the activity
shown in the side panel, over one :class:`~learch_app.session.Session`.

The activities, ``Demonstrate``, ``Train``, ``Compare``, ``Correct`` (docs/design.md §6), are the
list :data:`learch_app.tabs.ACTIVITIES`, one module each in :mod:`learch_app.tabs`; the page
builds each one's folder and button and otherwise calls only their common interface
(:class:`~learch_app.tabs.base.ActivityTab`). The row of activity buttons at the top of the panel
shows one activity's controls at a time. The page (not only the browser) knows which one is shown:
the scene draws that activity's worlds (:mod:`learch_app.scene`) and the keys act on it and on
nothing else. (viser's own tab group keeps the selected tab in the browser only.)

Every callback is tiny: it calls one session method (through
:meth:`~learch_app.tabs.base.Page.attempt`, which turns a refused action into a notification) and
then its tab's redraw, which reads the episode's frozen view, updates the handles inside
``client.atomic()`` and, if that activity is shown, the scene. The replay ticker of
:mod:`learch_app.server` calls :meth:`ClientView.tick` to pace Play and refresh plots.

Keyboard (viser's camera already uses the arrow keys and W/A/S/D/Q/E): ``I`` up, ``J`` left,
``K`` down, ``L`` right, ``Space`` stop, ``U`` undo, for the activity shown: Demonstrate, or
Correct once taken over (elsewhere a key is refused with a notification).
"""

from __future__ import annotations

import viser

from learch_app import text
from learch_app.frames import arrange, render_marks
from learch_app.scene import WorldScene
from learch_app.session import Session
from learch_app.tabs import ACTIVITIES
from learch_app.tabs.base import ActivityTab, ButtonRow, Page
from learch.core.world import COMMANDS
from learch.render.legend import render_legend

HOTKEYS = {"up": "I", "left": "J", "stop": "space", "right": "L", "down": "K"}
UNDO_HOTKEY = "U"
PANEL_WIDTH = 420
"""Pixels; the scene fills the rest of the window (860 pixels of a 1280-wide one)."""
SHOWN = "● "
"""Marks the activity shown in the row of activity buttons."""


def activity_label(activity: str, shown: bool) -> str:
    return (SHOWN if shown else "") + str(activity)


class ClientView:
    """The activities of one browser tab (:data:`learch_app.tabs.ACTIVITIES`), its scene, and
    the session they drive."""

    def __init__(self, client: viser.ClientHandle, session: Session):
        self.client = client
        self.session = session
        self.state = session.state
        self.page = Page(client, session)
        self.closed = False
        gui = client.gui
        gui.configure_theme(control_width="medium", show_share_button=False)
        gui.main_panel.dock_left()
        gui.main_panel.set_width(PANEL_WIDTH)
        gui.add_markdown(text.title(session.state.learner))
        labels = tuple(a.label for a in ACTIVITIES)
        self.gui_activity = ButtonRow(gui, "Activity", {
            activity_label(a, shown): a for a in labels for shown in (False, True)
        }, shown=self._activity_labels(labels))
        self.sections = {a: gui.add_folder(a, visible=a == session.visible) for a in labels}
        self.tabs: dict[str, ActivityTab] = {}
        """The activities by label, in the order of their buttons."""
        for activity in ACTIVITIES:
            self.tabs[activity.label] = activity.build(self.page, self.sections[activity.label],
                                                       dict(self.tabs))
        self._add_view_folder(gui)
        self.scene = WorldScene(client)
        self.scene.on_resize = self.redraw_scene
        for label, tab in self.tabs.items():
            tab.on_picture = lambda label=label: self.redraw_scene(label)
        self._models_version = session.training_version()
        self.gui_keys = tuple(
            gui.add_command(f"{text.command_label(c)} ({HOTKEYS[c]})", hotkey=HOTKEYS[c])
            for c in COMMANDS
        )
        self.gui_key_undo = gui.add_command(f"Undo ({UNDO_HOTKEY})", hotkey=UNDO_HOTKEY)
        self._wire()
        self.redraw_all()

    def __getattr__(self, name: str):
        """``view.compare``, ``view.train``, ...: the activity of that label (lower case);
        ``view.saved``: the saved list of Demonstrate."""
        tabs = self.__dict__.get("tabs", {})
        for label, tab in tabs.items():
            if label.lower() == name:
                return tab
        if name == "saved" and "Demonstrate" in tabs:
            return tabs["Demonstrate"].saved
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    def _activity_labels(self, labels=None) -> tuple[str, ...]:
        labels = tuple(self.tabs) if labels is None else labels
        return tuple(activity_label(a, a == self.session.visible) for a in labels)

    def _add_view_folder(self, gui) -> None:
        with gui.add_folder("View and legend"):
            self.gui_plan = gui.add_checkbox("Show plans", True,
                                             hint="the N-step plan of each LEARCH policy")
            self.gui_fit = gui.add_button("Fit view", icon=viser.Icon.ZOOM_RESET)
            gui.add_markdown(text.PLAN_HELP)
            gui.add_image(render_legend(PANEL_WIDTH - 40), format="png")

    def _wire(self) -> None:
        page = self.page
        self.gui_activity.on_click(page, self.show)

        @self.gui_plan.on_update
        @page.ordered
        def _(_) -> None:
            self.redraw_scene()

        @self.gui_fit.on_click
        @page.ordered
        def _(_) -> None:
            self.scene.fit()

        for command, key in zip(COMMANDS, self.gui_keys):
            @key.on_trigger
            @page.ordered
            def _(_, command=command) -> None:
                driven = page.attempt(self.session.key_command, command)
                if driven is not None:
                    self.tabs[driven].after_key()

        @self.gui_key_undo.on_trigger
        @page.ordered
        def _(_) -> None:
            driven = page.attempt(self.session.key_undo)
            if driven is not None:
                self.tabs[driven].draw()

    def show(self, activity: str) -> None:
        """Show one activity: its controls in the panel, its worlds in the scene."""
        self.session.show(activity)
        with self.page.drawing():
            for a, folder in self.sections.items():
                folder.visible = a == activity
            self.gui_activity.show(self._activity_labels())
        self.redraw_scene()
        self.scene.fit()

    def redraw_scene(self, activity: str | None = None) -> None:
        """Draw the worlds of the activity shown (if ``activity`` is given, only if it is the
        one shown); an activity with no picture (Train before its first model) shows the
        first activity's (the Demonstrate world). One redraw at a time: the scene's lock."""
        shown = self.session.visible
        if activity is not None and activity != shown:
            return
        with self.scene.lock:
            if self.closed:  # the tab has gone: its scene messages would never be delivered
                return
            picture = self.tabs[shown].picture() or next(iter(self.tabs.values())).picture()
            width, height = self.scene.canvas()
            cell, columns = arrange(picture, width, height)
            self.scene.show(render_marks(picture, cell, show_plan=self.gui_plan.value),
                            columns)

    def close(self) -> None:
        """The tab has gone: stop its input thread once the queued events have run."""
        self.closed = True
        self.page.close()

    def redraw_all(self) -> None:
        """Every activity's panel (and what the ticker keeps current, the saved list), then
        the scene."""
        for tab in self.tabs.values():
            tab.draw()
        for tab in self.tabs.values():
            tab.tick(False)
        self.redraw_scene()

    def tick(self, now: float) -> None:
        """Called by the server's ticker a few times per second: replays, plots, lists."""
        if self.closed:
            return
        changed = self.session.advance(now)
        version = self.session.training_version()
        models = version != self._models_version
        self._models_version = version
        for label, tab in self.tabs.items():
            moved = models and tab.models_changed()
            tab.tick(bool(changed.get(label)) or moved)
