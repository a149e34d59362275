"""The Compare tab: two policies replayed side by side from the same start, with live figures
and an end-of-episode verdict per side (DESIGN §5, §6)."""

from __future__ import annotations

import numpy as np
import viser

from app import text
from app.episodes.common import Play, StartMode
from app.episodes.compare import CompareView, SideView
from app.policies import PolicyKey
from app.session import Activity
from app.tabs.base import ButtonRow, Page, set_options
from learch.render import image as render

PLAY, PAUSE, STEP, RESET = "Play", "Pause", "Step", "Reset"
"""The replay buttons; the first shows Play or Pause, what a click on it does."""
SIDE_PIXELS = 540
"""Width (or height) of one side's map, so that two fit the panel."""


def _cell(side: SideView) -> int:
    scenario = side.worlds[0].scenario
    return max(10, min(render.default_cell(scenario.width, scenario.height),
                       SIDE_PIXELS // max(scenario.width, scenario.height)))


def compare_image(view: CompareView) -> np.ndarray:
    return render.side_by_side([
        render.render_world(side.worlds[-1], title=side.key.label, note=text.side_note(side),
                            trail=[w.robot for w in side.worlds[:-1]], cell=_cell(side))
        for side in view.sides
    ])


class CompareTab:
    """Handles of the Compare tab, each wired to one method of the Compare episode."""

    def __init__(self, page: Page, tabs: viser.GuiTabGroupHandle):
        self.page = page
        self.episode = page.session.compare
        view = self.episode.view()
        labels = [key.label for key in page.state.policy_keys()]
        names = page.state.scenario_names()
        gui = page.client.gui
        with tabs.add_tab(Activity.COMPARE.value, viser.Icon.LAYOUT_COLUMNS):
            self.gui_image = gui.add_image(compare_image(view), format="png")
            self.gui_replay = ButtonRow(gui, "Replay", {
                PLAY: self.episode.toggle_play, PAUSE: self.episode.toggle_play,
                STEP: self.episode.step, RESET: self.episode.reset,
            }, shown=(PLAY, STEP, RESET))
            self.gui_speed = gui.add_slider("Speed (ticks/s)", min=1, max=30, step=1,
                                            initial_value=int(view.speed))
            self.gui_left = gui.add_dropdown("Left", labels,
                                             initial_value=view.sides[0].key.label)
            self.gui_right = gui.add_dropdown("Right", labels,
                                              initial_value=view.sides[1].key.label)
            self.gui_scenario = gui.add_dropdown("Scenario", names,
                                                 initial_value=view.scenario.name)
            self.gui_start = gui.add_dropdown("Start", [m.value for m in StartMode],
                                              initial_value=view.start_mode.value)
            self.gui_summary = gui.add_markdown("")
        self._wire()

    def _wire(self) -> None:
        page, episode = self.page, self.episode
        def run(action) -> None:
            page.attempt(action)
            self.draw()

        self.gui_replay.on_click(page, run)

        @self.gui_speed.on_update
        @page.ordered
        def _(_) -> None:
            page.session.set_replay_speed(self.gui_speed.value)

        for index, dropdown in enumerate((self.gui_left, self.gui_right)):
            @dropdown.on_update
            @page.ordered
            def _(_, index=index, dropdown=dropdown) -> None:
                page.attempt(episode.set_policy, index, PolicyKey.parse(dropdown.value))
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

    def show_policies(self, labels: tuple[str, ...]) -> None:
        """The policies offered changed (an N trained or dropped)."""
        with self.page.drawing():
            set_options(self.gui_left, labels)
            set_options(self.gui_right, labels)

    def draw(self) -> None:
        view = self.episode.view()
        image = compare_image(view)
        with self.page.drawing():
            self.gui_image.image = image
            self.gui_replay.show((PAUSE if view.play is Play.PLAYING else PLAY, STEP, RESET))
            self.gui_summary.content = text.compare_summary(view)
