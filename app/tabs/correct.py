"""The Correct tab: a LEARCH model drives (its plan shown), the person steps back or takes
over and hands back, and the page shows the retrained model's command at the take-over tick,
whether the fix held, and which model version drives (docs/design.md §6). When the robot asks for
help, play pauses and the panel says why: **Take over** or **Go on** (docs/design.md §8)."""

from __future__ import annotations

from typing import Callable

import viser

from learch_app import text
from learch_app.episodes.common import Play
from learch_app.episodes.correct import CorrectPhase
from learch_app.frames import Picture, correct_picture
from learch_app.policies import PolicyKey
from learch_app.tabs.base import (ActivityTab, ButtonRow, Page, command_row, offering, set_options,
                                  show_costs,
                                  show_commands, show_start, start_options, start_value,
                                  wire_scenario_and_start)
from learch_app.tabs.saved import SavedPanel

PLAY, PAUSE, BACK, STEP, RESET = "Play model", "Pause model", "Back", "Step model", \
    "Reset episode"
"""The drive buttons; the first shows Play or Pause, what a click on it does."""
UNDO, HAND_BACK = "Undo correction", "Hand back"


def learch_labels(keys: list[PolicyKey]) -> tuple[str, ...]:
    return tuple(key.label for key in keys if key.learned)


class CorrectTab(ActivityTab):
    """Handles of the Correct tab, each wired to one method of the Correct episode."""

    label = "Correct"

    @classmethod
    def build(cls, page: Page, section, built) -> "CorrectTab":
        """A correction handed back is saved: the saved list of Demonstrate shows it."""
        return cls(page, section, built["Demonstrate"].saved)

    def __init__(self, page: Page, section, saved: SavedPanel):
        self.page = page
        self.saved = saved
        self.episode = page.session.correct
        self.on_picture: Callable[[], None] = lambda: None
        view = self.episode.view()
        gui = page.client.gui
        episode = self.episode
        with section:
            self.gui_drive = ButtonRow(gui, "Drive", {
                PLAY: episode.toggle_play, PAUSE: episode.toggle_play, BACK: episode.back,
                STEP: episode.step, RESET: episode.reset,
            }, shown=(PLAY, BACK, STEP, RESET))
            self.gui_tick = gui.add_slider("Tick", min=0, max=1, step=1, initial_value=0,
                                           disabled=True)
            self.gui_take = gui.add_button("Take over", color="orange",
                                           icon=viser.Icon.HAND_STOP)
            self.gui_go_on = gui.add_button("Go on", icon=viser.Icon.PLAYER_TRACK_NEXT,
                                            disabled=True)
            self.gui_commands = command_row(gui, "Command ")
            self.gui_yours = ButtonRow(gui, "Yours", {UNDO: episode.undo,
                                                      HAND_BACK: episode.hand_back})
            self.gui_keep = gui.add_button("Keep correction", icon=viser.Icon.CHECK,
                                           disabled=True)
            self.gui_status = gui.add_markdown("")
            self.gui_costs = gui.add_markdown("")
            self.gui_model = gui.add_dropdown(
                "Model", offering(learch_labels(page.state.policy_keys()), view.key.label),
                initial_value=view.key.label)
            self.gui_scenario = gui.add_dropdown("Scenario", page.state.scenario_names(),
                                                 initial_value=view.scenario.name)
            self.gui_start = gui.add_dropdown("Start", start_options(view),
                                              initial_value=start_value(view))
            gui.add_markdown(text.CORRECT_HELP)
        self._wire()

    def _wire(self) -> None:
        page, episode = self.page, self.episode

        def drive(action) -> None:
            page.attempt(action)
            self.draw()

        def yours(action) -> None:
            page.attempt(action)
            self.draw()
            self.saved.draw()

        def give(command: str) -> None:
            page.attempt(episode.command, command)
            self.draw()

        self.gui_drive.on_click(page, drive)
        self.gui_yours.on_click(page, yours)
        self.gui_commands.on_click(page, give)

        @self.gui_tick.on_update
        @page.ordered
        def _(event) -> None:
            if event.client is not None:  # the person moved it (not a redraw)
                drive(lambda: episode.seek(self.gui_tick.value))

        @self.gui_take.on_click
        @page.ordered
        def _(_) -> None:
            page.attempt(episode.take_over)
            self.draw()

        @self.gui_go_on.on_click
        @page.ordered
        def _(_) -> None:
            page.attempt(episode.go_on)
            self.draw()

        @self.gui_keep.on_click
        @page.ordered
        def _(_) -> None:
            page.attempt(episode.keep)
            self.draw()

        self._wire_choices()

    def _wire_choices(self) -> None:
        """The dropdowns: a refused change (while taken over) puts the old value back."""
        page, episode = self.page, self.episode

        @self.gui_model.on_update
        @page.ordered
        def _(event) -> None:
            if event.client is not None:
                page.attempt(episode.set_model, PolicyKey.parse(self.gui_model.value))
                self.draw()

        wire_scenario_and_start(page, episode, self.gui_scenario, self.gui_start, self.draw)

    def show_policies(self, keys: list[PolicyKey]) -> None:
        """The models offered changed (an N trained or dropped)."""
        with self.page.drawing():
            set_options(self.gui_model, learch_labels(keys), self.episode.view().key.label)

    def models_changed(self) -> bool:
        """The model waited for may drive now; the dropdown offers the N trained."""
        changed = self.episode.refresh_missing()
        self.show_policies(self.page.state.policy_keys())
        return changed or self.episode.view().phase is CorrectPhase.RETRAINING  # its progress

    def picture(self) -> Picture:
        picture = correct_picture(self.episode.view())
        show_costs(self.page, self.gui_costs, picture)
        return picture

    def draw(self) -> None:
        view = self.episode.view()
        driving = view.phase in (CorrectPhase.DRIVING, CorrectPhase.RETRAINED)
        with self.page.drawing():
            self.gui_drive.show((PAUSE if view.play is Play.PLAYING else PLAY, BACK, STEP,
                                 RESET))
            last = len(view.worlds) - 1
            self.gui_tick.max = max(1, last)
            self.gui_tick.value = view.shown_index
            self.gui_tick.disabled = last == 0 or not driving
            show_commands(self.gui_commands, view.scenario.commands)
            self.gui_take.disabled = not driving
            self.gui_go_on.disabled = view.asking is None
            self.gui_keep.disabled = view.verdict is None or not view.verdict.rolled_back
            if view.key.label in self.gui_model.options:
                self.gui_model.value = view.key.label
            self.gui_scenario.value = view.scenario.name
            show_start(self.gui_start, view)
            self.gui_status.content = text.correct_status(view)
        self.on_picture()
