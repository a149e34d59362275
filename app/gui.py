"""The page of one browser tab: the worlds in viser's 3-D scene, the controls of the activity
shown in the side panel, over one :class:`~learch_app.session.Session`.

Four activities, ``Demonstrate``, ``Train``, ``Compare``, ``Correct`` (docs/design.md §6), one module
each in :mod:`learch_app.tabs`. The row of activity buttons at the top of the panel shows one
activity's controls at a time. The page (not only the browser) knows which one is shown:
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

import threading

import viser

from learch_app import text
from learch_app.frames import arrange, render_marks
from learch_app.scene import WorldScene
from learch_app.session import Activity, Session
from learch_app.tabs.base import ButtonRow, Page
from learch_app.tabs.compare import CompareTab
from learch_app.tabs.correct import CorrectTab
from learch_app.tabs.demonstrate import DemonstrateTab
from learch_app.tabs.train import TrainTab
from learch.core.world import COMMANDS
from learch.render.legend import render_legend

HOTKEYS = {"up": "I", "left": "J", "stop": "space", "right": "L", "down": "K"}
UNDO_HOTKEY = "U"
PANEL_WIDTH = 420
"""Pixels; the scene fills the rest of the window (860 pixels of a 1280-wide one)."""
SHOWN = "● "
"""Marks the activity shown in the row of activity buttons."""


def activity_label(activity: Activity, shown: bool) -> str:
    return (SHOWN if shown else "") + activity.value


class ClientView:
    """The activities of one browser tab, its scene, and the session they drive."""

    def __init__(self, client: viser.ClientHandle, session: Session):
        self.client = client
        self.session = session
        self.state = session.state
        self.page = Page(client, session)
        self._scene_lock = threading.Lock()
        self.closed = False
        gui = client.gui
        gui.configure_theme(control_width="medium", show_share_button=False)
        gui.main_panel.dock_left()
        gui.main_panel.set_width(PANEL_WIDTH)
        gui.add_markdown(text.title(session.state.learner))
        self.gui_activity = ButtonRow(gui, "Activity", {
            activity_label(a, shown): a for a in Activity for shown in (False, True)
        }, shown=self._activity_labels())
        self.sections = {a: gui.add_folder(a.value, visible=a is session.visible)
                         for a in Activity}
        self.demonstrate = DemonstrateTab(self.page, self.sections[Activity.DEMONSTRATE])
        self.saved = self.demonstrate.saved
        self.train = TrainTab(self.page, self.sections[Activity.TRAIN],
                              session.demonstrate.view().scenario.name)
        self.compare = CompareTab(self.page, self.sections[Activity.COMPARE])
        self.correct = CorrectTab(self.page, self.sections[Activity.CORRECT], self.saved)
        self._add_view_folder(gui)
        self.scene = WorldScene(client)
        self.scene.on_resize = self.redraw_scene
        self.tabs = {Activity.DEMONSTRATE: self.demonstrate, Activity.TRAIN: self.train,
                     Activity.COMPARE: self.compare, Activity.CORRECT: self.correct}
        for activity, tab in self.tabs.items():
            tab.on_picture = lambda activity=activity: self.redraw_scene(activity)
        self.gui_keys = tuple(
            gui.add_command(f"{text.command_label(c)} ({HOTKEYS[c]})", hotkey=HOTKEYS[c])
            for c in COMMANDS
        )
        self.gui_key_undo = gui.add_command(f"Undo ({UNDO_HOTKEY})", hotkey=UNDO_HOTKEY)
        self._wire()
        self.redraw_all()

    def _activity_labels(self) -> tuple[str, ...]:
        return tuple(activity_label(a, a is self.session.visible) for a in Activity)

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
                page.attempt(self.session.key_command, command)
                self.demonstrate.draw()
                self.correct.draw()
                self.demonstrate.announce_end()

        @self.gui_key_undo.on_trigger
        @page.ordered
        def _(_) -> None:
            page.attempt(self.session.key_undo)
            self.demonstrate.draw()
            self.correct.draw()

    def show(self, activity: Activity) -> None:
        """Show one activity: its controls in the panel, its worlds in the scene."""
        self.session.show(activity)
        with self.page.drawing():
            for a, folder in self.sections.items():
                folder.visible = a is activity
            self.gui_activity.show(self._activity_labels())
        self.redraw_scene()
        self.scene.fit()

    def redraw_scene(self, activity: Activity | None = None) -> None:
        """Draw the worlds of the activity shown (if ``activity`` is given, only if it is the
        one shown). Train shows what each model plans at the start, or before the first
        model the Demonstrate world."""
        shown = self.session.visible
        if activity is not None and activity is not shown:
            return
        with self._scene_lock:
            if self.closed:  # the tab has gone: its scene messages would never be delivered
                return
            picture = self.tabs[shown].picture() or self.demonstrate.picture()
            width, height = self.scene.canvas()
            cell, columns = arrange(picture, width, height)
            self.scene.show(render_marks(picture, cell, show_plan=self.gui_plan.value),
                            columns)

    def close(self) -> None:
        """The tab has gone: stop its input thread once the queued events have run."""
        self.closed = True
        self.page.close()

    def redraw_all(self) -> None:
        self.demonstrate.draw()
        self.saved.draw()
        self.train.draw()
        self.compare.draw()
        self.correct.draw()
        self.redraw_scene()

    def tick(self, now: float) -> None:
        """Called by the server's ticker a few times per second: replays, plots, lists."""
        if self.closed:
            return
        compare_changed, correct_changed, watch_changed = self.session.advance(now)
        if self.state.trainer.version != self.train.version:
            self.train.draw()
            compare_changed = self.session.compare.refresh_missing() or compare_changed
            correct_changed = self.session.correct.refresh_missing() or correct_changed
            keys = self.state.policy_keys()
            self.compare.show_policies(tuple(key.label for key in keys))
            self.correct.show_policies(keys)
        if compare_changed:
            self.compare.draw()
        if correct_changed:
            self.correct.draw()
        if watch_changed:
            self.demonstrate.draw()
        if self.state.version != self.saved.version:
            self.saved.draw()
