"""The Demonstrate tab: the person drives the robot with buttons or keys and saves the
episode as a ``human`` demonstration (docs/design.md §6); a draft left by a reload is offered back; a
saved demonstration can be watched on a timeline; the saved demonstrations below it."""

from __future__ import annotations

from typing import Callable

import viser

from learch_app import text
from learch_app.episodes.common import Play, StartMode
from learch_app.episodes.demonstrate import DemoPhase
from learch_app.frames import Picture, demonstrate_picture
from learch_app.tabs.base import (ActivityTab, ButtonRow, Page, command_row, set_options,
                                  show_commands, start_options, start_value)
from learch_app.tabs.confirm import confirm
from learch_app.tabs.saved import SavedPanel

RESUME, DROP = "Resume draft", "Drop draft"
PLAY, PAUSE, BACK, STEP, RECORD = "Play", "Pause", "Back", "Step", "Back to recording"
"""The buttons of the timeline of a demonstration watched."""


class DemonstrateTab(ActivityTab):
    """Handles of the Demonstrate tab, each wired to one method of the Demonstrate episode."""

    label = "Demonstrate"

    def __init__(self, page: Page, section):
        self.page = page
        self.episode = page.session.demonstrate
        self.on_picture: Callable[[], None] = lambda: None
        """Called after each redraw: the scene shows this tab's picture if it is shown."""
        view = self.episode.view()
        gui = page.client.gui
        episode = self.episode
        with section:
            self.gui_commands = command_row(gui, "Command")
            self.gui_undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP)
            self.gui_finish = gui.add_button("Finish", color="green",
                                             icon=viser.Icon.DEVICE_FLOPPY)
            self.gui_discard = gui.add_button("Discard", color="red", icon=viser.Icon.TRASH)
            self.gui_scenario = gui.add_dropdown("Scenario", page.state.scenario_names(),
                                                 initial_value=view.scenario.name)
            self.gui_start = gui.add_dropdown("Start", self._start_options(view),
                                              initial_value=self._start_value(view))
            # what changes height (the status, the draft offer) comes after the controls a
            # recording uses, so none of them moves under the pointer when it changes
            self.gui_status = gui.add_markdown("")
            self.gui_draft = gui.add_markdown("", visible=False)
            self.gui_draft_row = ButtonRow(gui, "Draft", {RESUME: episode.resume_draft,
                                                          DROP: self._ask_drop})
            self.gui_keys_help = gui.add_markdown(text.KEYS_HELP)
            self.saved = SavedPanel(page)
            # the player takes the place of the button that starts it, so it is in view then
            self.gui_watch = ButtonRow(gui, "Watching", {
                PLAY: episode.toggle_play, PAUSE: episode.toggle_play, BACK: episode.back,
                STEP: episode.forward, RECORD: episode.stop_watching,
            }, shown=(PLAY, BACK, STEP, RECORD))
            self.gui_tick = gui.add_slider("Tick", min=0, max=1, step=1, initial_value=0,
                                           visible=False)
            self.gui_watch_saved = gui.add_button("Watch the saved file picked",
                                                  icon=viser.Icon.PLAYER_PLAY)
        self._announced = False
        self._wire()

    def _wire(self) -> None:
        page, episode = self.page, self.episode

        def give(command: str) -> None:
            page.attempt(episode.command, command)
            self.draw()
            self.announce_end()

        def run(action) -> None:
            page.attempt(action)
            self.draw()

        self.gui_commands.on_click(page, give)
        self.gui_draft_row.on_click(page, self._draft_button)
        self.gui_watch.on_click(page, run)

        @self.gui_undo.on_click
        @page.ordered
        def _(_) -> None:
            page.attempt(episode.undo)
            self.draw()

        @self.gui_finish.on_click
        @page.ordered
        def _(_) -> None:
            entry = page.attempt(episode.finish)
            if entry is not None:
                page.notify("Saved", text.saved_notice(entry))
            self.draw()
            self.saved.draw()

        @self.gui_discard.on_click
        @page.ordered
        def _(_) -> None:
            commands = len(episode.view().commands)
            if not commands:
                run(episode.discard)
                return
            confirm(page, "Discard the recording?", text.discard_body(commands),
                    "Discard for good", lambda: run(episode.discard))

        @self.gui_tick.on_update
        @page.ordered
        def _(event) -> None:
            if event.client is not None:  # the person moved it (not a redraw)
                run(lambda: episode.seek(self.gui_tick.value))

        @self.gui_watch_saved.on_click
        @page.ordered
        def _(_) -> None:
            run(lambda: episode.watch(self.saved.gui_pick.value))

        @self.gui_scenario.on_update
        @page.ordered
        def _(event) -> None:
            if event.client is not None:  # not a redraw showing a resumed draft's scenario
                if self.gui_scenario.value != episode.view().scenario.name:
                    self._change("Scenario", episode.set_scenario, self.gui_scenario.value)

        @self.gui_start.on_update
        @page.ordered
        def _(event) -> None:
            if event.client is not None:
                view, value = episode.view(), self.gui_start.value
                if value != self._start_value(view):
                    listed = self._start_options(view)
                    if value in {m.value for m in StartMode}:
                        self._change("Start", episode.set_start_mode, StartMode(value))
                    elif value in listed:
                        self._change("Start", episode.set_listed_start,
                                     listed.index(value) - len(StartMode) + 1)

    _start_options = staticmethod(start_options)
    _start_value = staticmethod(start_value)

    def _draft_button(self, action) -> None:
        if action == self._ask_drop:
            self._ask_drop()
        else:
            self.page.attempt(action)
            self.draw()

    def _change(self, what: str, action, value) -> None:
        """A Scenario or Start change: asks first during a recording, which is kept as a
        draft of the tab."""
        view = self.episode.view()

        def run() -> None:
            self.page.attempt(action, value)
            self.draw()

        if not view.commands or view.watching is not None:
            run()
            return
        confirm(self.page, f"Change {what} during a recording?",
                text.change_keeps_draft_body(what, len(view.commands)),
                f"Change {what}, keep the draft", run, on_cancel=self.draw, color="blue",
                icon=viser.Icon.DEVICE_FLOPPY)

    def _ask_drop(self) -> None:
        """Drop draft: asks first (the draft is deleted for good)."""
        draft = self.episode.view().draft
        if draft is None:
            self.page.attempt(self.episode.drop_draft)  # says there is none
            self.draw()
            return

        def drop() -> None:
            self.page.attempt(self.episode.drop_draft, draft)
            self.draw()

        confirm(self.page, "Drop the draft?", text.drop_draft_body(draft), "Drop for good",
                drop)

    def announce_end(self) -> None:
        """Once per episode, when it has ended by itself: ask to save or discard."""
        view = self.episode.view()
        if view.phase is DemoPhase.ENDED and not self._announced:
            self._announced = True
            title, body, color = text.demo_end_notice(view.world)
            self.page.notify(title, body, color=color)
        elif view.phase is not DemoPhase.ENDED:
            self._announced = False

    def after_key(self) -> None:
        self.draw()
        self.announce_end()

    def tick(self, changed: bool) -> None:
        """A watched demonstration plays on; the saved list follows every tab's saves."""
        if changed:
            self.draw()
        if self.page.state.version != self.saved.version:
            self.saved.draw()

    def picture(self) -> Picture:
        return demonstrate_picture(self.episode.view())

    def draw(self) -> None:
        view = self.episode.view()
        watching = view.watching is not None
        with self.page.drawing():
            show_commands(self.gui_commands, view.scenario.commands)
            # greyed out, not hidden, while watching: nothing below moves (viser cannot grey
            # out a button group: the command row stays, and a command is refused then)
            for handle in (self.gui_undo, self.gui_finish, self.gui_discard):
                handle.disabled = watching
            self.gui_draft.visible = view.draft is not None and not watching
            self.gui_draft_row.handle.visible = self.gui_draft.visible
            if view.draft is not None:
                self.gui_draft.content = text.draft_offer(view.draft, view.drafts_waiting)
            self.gui_watch.handle.visible = watching
            self.gui_watch_saved.visible = not watching
            self.gui_tick.visible = watching
            if watching:
                w = view.watching
                self.gui_watch.show((PAUSE if view.play is Play.PLAYING else PLAY, BACK, STEP,
                                     RECORD))
                self.gui_tick.max = max(1, len(w.worlds) - 1)
                self.gui_tick.value = w.shown_index
            self.gui_scenario.value = view.scenario.name
            set_options(self.gui_start, tuple(self._start_options(view)))
            self.gui_start.value = self._start_value(view)
            self.gui_status.content = text.demo_status(view)
        self.on_picture()
