"""The Demonstrate tab: the person drives the robot with buttons or keys and saves the
episode as a ``human`` demonstration (DESIGN §6); the saved demonstrations below it."""

from __future__ import annotations

import numpy as np
import viser

from app import text
from app.episodes.common import StartMode
from app.episodes.demonstrate import DemonstrateView, DemoPhase
from app.session import Activity
from app.tabs.base import Page, command_row, show_commands
from app.tabs.saved import SavedPanel
from learch.render import image as render


def demo_image(view: DemonstrateView) -> np.ndarray:
    note = "episode over" if view.phase is DemoPhase.ENDED else ""
    return render.render_world(view.world, title=Activity.DEMONSTRATE.value,
                               trail=[w.robot for w in view.worlds[:-1]], note=note)


class DemonstrateTab:
    """Handles of the Demonstrate tab, each wired to one method of the Demonstrate episode."""

    def __init__(self, page: Page, tabs: viser.GuiTabGroupHandle):
        self.page = page
        self.episode = page.session.demonstrate
        view = self.episode.view()
        gui = page.client.gui
        with tabs.add_tab(Activity.DEMONSTRATE.value, viser.Icon.HAND_FINGER):
            self.gui_image = gui.add_image(demo_image(view), format="png")
            self.gui_status = gui.add_markdown("")
            self.gui_commands = command_row(gui, "Command")
            self.gui_undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP)
            self.gui_finish = gui.add_button("Finish", color="green",
                                             icon=viser.Icon.DEVICE_FLOPPY)
            self.gui_discard = gui.add_button("Discard", color="red", icon=viser.Icon.TRASH)
            self.gui_scenario = gui.add_dropdown("Scenario", page.state.scenario_names(),
                                                 initial_value=view.scenario.name)
            self.gui_start = gui.add_dropdown("Start", [m.value for m in StartMode],
                                              initial_value=view.start_mode.value)
            gui.add_markdown(text.KEYS_HELP)
            self.saved = SavedPanel(page)
        self._announced = False
        self._wire()

    def _wire(self) -> None:
        page, episode = self.page, self.episode

        def give(command: str) -> None:
            page.attempt(episode.command, command)
            self.draw()
            self.announce_end()

        self.gui_commands.on_click(page, give)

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
            page.attempt(episode.discard)
            self.draw()

        @self.gui_scenario.on_update
        @page.ordered
        def _(_) -> None:
            page.attempt(episode.set_scenario, self.gui_scenario.value)
            self.draw()

        @self.gui_start.on_update
        @page.ordered
        def _(_) -> None:
            page.attempt(episode.set_start_mode, StartMode(self.gui_start.value))
            self.draw()

    def announce_end(self) -> None:
        """Once per episode, when it has ended by itself: ask to save or discard."""
        view = self.episode.view()
        if view.phase is DemoPhase.ENDED and not self._announced:
            self._announced = True
            title, body, color = text.demo_end_notice(view.world)
            self.page.notify(title, body, color=color)
        elif view.phase is not DemoPhase.ENDED:
            self._announced = False

    def draw(self) -> None:
        view = self.episode.view()
        image = demo_image(view)
        with self.page.drawing():
            self.gui_image.image = image
            show_commands(self.gui_commands, view.scenario.commands)
            self.gui_status.content = text.demo_status(view)
