"""The Compare tab: two policies replayed side by side from the same start, with a timeline
(step back, scrub), live figures, each side's model version, an end-of-episode verdict per
side, and an export of the replay as GIF or MP4 (docs/design.md §5, §6)."""

from __future__ import annotations

import re
import time
from typing import Callable

import viser

from learch_app import text
from learch_app.episodes.common import Play
from learch_app.frames import Picture, compare_picture, compare_tracks
from learch_app.policies import PolicyKey
from learch_app.tabs.base import (ActivityTab, ButtonRow, Page, offering, set_options, show_costs,
                                  show_start,
                                  start_options, start_value, wire_scenario_and_start)
from learch.render.image import side_by_side
from learch.render.movie import encode_movie, frame_count, track_image

PLAY, PAUSE, BACK, STEP, RESET = "Play", "Pause", "Back", "Step", "Reset"
"""The replay buttons; the first shows Play or Pause, what a click on it does."""
GIF, MP4 = "GIF", "MP4"
EXPORT_FPS = 8.0


def export(view, suffix: str, progress: Callable[[int, int], None] = lambda k, n: None
           ) -> tuple[str, bytes, int]:
    """The replay of ``view`` (every tick played, plans drawn) as a movie: name, bytes, frames.
    ``progress(k, n)`` is called after each of the ``n`` frames is drawn (``k`` = n: the
    encoding starts)."""
    tracks = compare_tracks(view)
    count = frame_count(tracks)
    frames = []
    for k in range(count):
        frames.append(side_by_side([track_image(t, k, show_plan=True) for t in tracks]))
        progress(k + 1, count)
    labels = "-vs-".join(re.sub(r"[^A-Za-z0-9]+", "", t.label.replace("LEARCH ", "")
                                .replace("+ shield", "shield")) for t in tracks)
    name = f"{view.scenario.name}-{labels}-{len(frames) - 1}ticks{suffix}"
    return name, encode_movie(frames, suffix, fps=EXPORT_FPS), len(frames)


PROGRESS_SECONDS = 0.3
"""An export's progress notice is updated at most this often."""


class CompareTab(ActivityTab):
    """Handles of the Compare tab, each wired to one method of the Compare episode."""

    label = "Compare"

    def __init__(self, page: Page, section):
        self.page = page
        self.episode = page.session.compare
        self.on_picture: Callable[[], None] = lambda: None
        view = self.episode.view()
        left, right = (side.key.label for side in view.sides)
        labels = offering((key.label for key in page.state.policy_keys()), left, right)
        names = page.state.scenario_names()
        gui = page.client.gui
        episode = self.episode
        with section:
            self.gui_replay = ButtonRow(gui, "Replay", {
                PLAY: episode.toggle_play, PAUSE: episode.toggle_play, BACK: episode.back,
                STEP: episode.step, RESET: episode.reset,
            }, shown=(PLAY, BACK, STEP, RESET))
            self.gui_tick = gui.add_slider("Tick", min=0, max=1, step=1, initial_value=0,
                                           disabled=True)
            self.gui_speed = gui.add_slider("Speed (ticks/s)", min=1, max=30, step=1,
                                            initial_value=int(view.speed))
            self.gui_rate = gui.add_markdown(text.rate_line(view.speed, None))
            self.gui_left = gui.add_dropdown("Left", labels, initial_value=left)
            self.gui_right = gui.add_dropdown("Right", labels, initial_value=right)
            self.gui_scenario = gui.add_dropdown("Scenario", names,
                                                 initial_value=view.scenario.name)
            self.gui_start = gui.add_dropdown("Start", start_options(view),
                                              initial_value=start_value(view))
            self.gui_export = ButtonRow(gui, "Export replay", {GIF: ".gif", MP4: ".mp4"})
            self.gui_summary = gui.add_markdown("")
            self.gui_models = gui.add_markdown("")
            self.gui_costs = gui.add_markdown("")
        self._wire()

    def _wire(self) -> None:
        page, episode = self.page, self.episode

        def run(action) -> None:
            page.attempt(action)
            self.draw()

        self.gui_replay.on_click(page, run)
        self.gui_export.on_click(page, self.send_export)

        @self.gui_tick.on_update
        @page.ordered
        def _(event) -> None:
            if event.client is not None:  # the person moved it (not a redraw)
                run(lambda: episode.seek(self.gui_tick.value))

        @self.gui_speed.on_update
        @page.ordered
        def _(_) -> None:
            page.session.set_replay_speed(self.gui_speed.value)
            self.draw()  # the rate line says the speed asked

        for index, dropdown in enumerate((self.gui_left, self.gui_right)):
            @dropdown.on_update
            @page.ordered
            def _(event, index=index, dropdown=dropdown) -> None:
                if event.client is not None:
                    page.attempt(episode.set_policy, index, PolicyKey.parse(dropdown.value))
                    self.draw()

        wire_scenario_and_start(page, episode, self.gui_scenario, self.gui_start, self.draw)

    def send_export(self, suffix: str) -> None:
        """Write the replay so far as a movie and send it to the browser, saying how far the
        drawing has got (a 251-frame GIF takes tens of seconds)."""
        view = self.episode.view()
        kind = suffix[1:].upper()
        progress = self.page.progress("Exporting",
                                      text.export_progress(kind, 0, view.last_index + 1))
        shown = [0.0]

        def say(k: int, n: int) -> None:
            now = time.monotonic()
            if k == n or now - shown[0] >= PROGRESS_SECONDS:
                shown[0] = now
                progress.say(text.export_progress(kind, k, n))

        try:
            result = self.page.attempt(export, view, suffix, say)
        finally:
            progress.close()
        if result is not None:
            name, data, frames = result
            self.page.download(name, data)  # under the page's GUI lock, as every change
            self.page.notify("Exported", text.export_done(name, frames, len(data)))

    def show_policies(self, labels: tuple[str, ...]) -> None:
        """The policies offered changed (an N trained or dropped)."""
        current = [side.key.label for side in self.episode.view().sides]
        with self.page.drawing():
            set_options(self.gui_left, labels, *current)
            set_options(self.gui_right, labels, *current)

    def models_changed(self) -> bool:
        """A side waiting for a model may start; the dropdowns offer the N trained."""
        changed = self.episode.refresh_missing()
        self.show_policies(tuple(key.label for key in self.page.state.policy_keys()))
        return changed

    def picture(self) -> Picture:
        picture = compare_picture(self.episode.view())
        show_costs(self.page, self.gui_costs, picture)
        return picture

    def draw(self) -> None:
        view = self.episode.view()
        with self.page.drawing():
            self.gui_replay.show((PAUSE if view.play is Play.PLAYING else PLAY, BACK, STEP,
                                  RESET))
            self.gui_tick.max = max(1, view.last_index)
            self.gui_tick.value = view.shown_index
            self.gui_tick.disabled = view.last_index == 0
            rate = text.rate_line(view.speed, self.episode.reached(time.monotonic()))
            if self.gui_rate.content != rate:
                self.gui_rate.content = rate
            self.gui_summary.content = text.compare_summary(view)
            self.gui_models.content = text.compare_models(view)
            show_start(self.gui_start, view)
        self.on_picture()
