"""The page of one browser tab: the four tab modules over one :class:`~app.session.Session`.

Four tabs, ``Demonstrate``, ``Train``, ``Compare``, ``Correct`` (DESIGN §6), one module each in
:mod:`app.tabs`. Every callback is tiny: it calls one session method (through
:meth:`~app.tabs.base.Page.attempt`, which turns a refused action into a notification) and
then its tab's redraw, which reads the episode's frozen view and updates the handles inside
``client.atomic()``. All state lives in the Session and the shared AppState; the replay
ticker of :mod:`app.server` calls :meth:`ClientView.tick` to pace Play and refresh plots.

Keyboard (viser's camera already uses the arrow keys and W/A/S/D/Q/E): ``I`` up, ``J`` left,
``K`` down, ``L`` right, ``Space`` stop, ``U`` undo. The keys drive Correct while it is taken
over, Demonstrate otherwise.
"""

from __future__ import annotations

import viser

from app import text
from app.session import Session
from app.tabs.base import Page
from app.tabs.compare import CompareTab
from app.tabs.correct import CorrectTab
from app.tabs.demonstrate import DemonstrateTab
from app.tabs.train import TrainTab
from learch.core.world import COMMANDS

HOTKEYS = {"up": "I", "left": "J", "stop": "space", "right": "L", "down": "K"}
UNDO_HOTKEY = "U"
PANEL_WIDTH = 940
"""Pixels; at 1280 wide, viser's notifications (about 300 px, right of the panel) still fit."""


class ClientView:
    """The tabs of one browser tab and the session they drive."""

    def __init__(self, client: viser.ClientHandle, session: Session):
        self.client = client
        self.session = session
        self.state = session.state
        self.page = Page(client, session)
        gui = client.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        gui.main_panel.dock_left()
        gui.main_panel.set_width(PANEL_WIDTH)
        gui.add_markdown(text.TITLE)
        self.gui_tabs = gui.add_tab_group()
        self.demonstrate = DemonstrateTab(self.page, self.gui_tabs)
        self.saved = self.demonstrate.saved
        self.train = TrainTab(self.page, self.gui_tabs, session.demonstrate.view().scenario.name)
        self.compare = CompareTab(self.page, self.gui_tabs)
        self.correct = CorrectTab(self.page, self.gui_tabs, self.saved)
        self.gui_keys = tuple(
            gui.add_command(f"{text.command_label(c)} ({HOTKEYS[c]})", hotkey=HOTKEYS[c])
            for c in COMMANDS
        )
        self.gui_key_undo = gui.add_command(f"Undo ({UNDO_HOTKEY})", hotkey=UNDO_HOTKEY)
        self._wire_keys()
        self.redraw_all()

    def _wire_keys(self) -> None:
        page = self.page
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

    def close(self) -> None:
        """The tab has gone: stop its input thread once the queued events have run."""
        self.page.close()

    def redraw_all(self) -> None:
        self.demonstrate.draw()
        self.saved.draw()
        self.train.draw()
        self.compare.draw()
        self.correct.draw()

    def tick(self, now: float) -> None:
        """Called by the server's ticker a few times per second: replays, plots, lists."""
        compare_changed, correct_changed = self.session.advance(now)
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
        if self.state.version != self.saved.version:
            self.saved.draw()
