"""The Train tab: which N are trained, pause, train more, and the paper's three error curves
per iteration for each model (DESIGN §3, §6), redrawn as the trainer publishes."""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot

from app import text
from app.session import Activity
from app.slots import SlotStatus
from app.tabs.base import Page

STEPS = range(1, 6)
"""The N the page offers."""
CURVES = (
    ("classifier training error", "#1f77b4"),
    ("error with loss", "#d62728"),
    ("error without loss", "#2ca02c"),
)
CURVE_FIELDS = ("classifier_error", "error_with_loss", "error_without_loss")


def curves(status: SlotStatus) -> tuple[np.ndarray, ...]:
    """The plot's data: iteration numbers and the three curves (a missing value repeats the
    one before it)."""
    history = status.history
    x = np.arange(1, len(history) + 1, dtype=float)
    columns = []
    for field in CURVE_FIELDS:
        values, last = [], 0.0
        for record in history:
            value = record.get(field)
            last = float(value) if value is not None else last
            values.append(last)
        columns.append(np.asarray(values, dtype=float))
    return (x, *columns)


def _add_plot(gui, n: int, visible: bool):
    empty = (np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))
    return gui.add_uplot(
        data=empty,
        series=(
            viser.uplot.Series(label="iteration"),
            *(viser.uplot.Series(label=label, stroke=colour, width=2)
              for label, colour in CURVES),
        ),
        title=f"N={n}: the paper's three errors per iteration",
        scales={"x": viser.uplot.Scale(time=False, auto=True),
                "y": viser.uplot.Scale(range=(0.0, 1.0))},
        legend=viser.uplot.Legend(show=True),
        aspect=4.0,
        visible=visible,
    )


class TrainTab:
    """Handles of the Train tab, wired to the shared trainer."""

    def __init__(self, page: Page, tabs: viser.GuiTabGroupHandle, scenario: str):
        self.page = page
        self.trainer = page.state.trainer
        steps = self.trainer.steps()
        gui = page.client.gui
        with tabs.add_tab(Activity.TRAIN.value, viser.Icon.CHART_LINE):
            self.gui_scenario = gui.add_dropdown("Models of", page.state.scenario_names(),
                                                 initial_value=scenario)
            self.gui_steps = tuple(gui.add_checkbox(f"N={n}", n in steps) for n in STEPS)
            self.gui_pause = gui.add_checkbox("Pause training", False)
            self.gui_more = gui.add_button("Train more", icon=viser.Icon.PLAYER_PLAY)
            self.gui_status = gui.add_markdown("")
            self.gui_plots = tuple(_add_plot(gui, n, n in steps) for n in STEPS)
        self.version = -1
        """The trainer version last drawn."""
        self._wire()

    def _wire(self) -> None:
        page, trainer = self.page, self.trainer
        for checkbox in self.gui_steps:
            @checkbox.on_update
            @page.ordered
            def _(_) -> None:
                page.attempt(trainer.set_steps, self.checked_steps())
                self.draw()

        @self.gui_pause.on_update
        @page.ordered
        def _(_) -> None:
            trainer.set_paused(self.gui_pause.value)
            self.draw()

        @self.gui_more.on_click
        @page.ordered
        def _(_) -> None:
            trainer.train_more(self.gui_scenario.value)
            self.draw()

        @self.gui_scenario.on_update
        @page.ordered
        def _(_) -> None:
            self.draw()

    def checked_steps(self) -> list[int]:
        return [n for n, box in zip(STEPS, self.gui_steps) if box.value]

    def draw(self) -> None:
        trainer = self.trainer
        with self.page.drawing():
            self.version = trainer.version
            scenario = self.gui_scenario.value
            statuses = trainer.status(scenario)
            steps = trainer.steps()
            for n, box in zip(STEPS, self.gui_steps):
                box.value = n in steps
            self.gui_pause.value = trainer.paused()
            by_n = {s.n: s for s in statuses}
            for n, plot in zip(STEPS, self.gui_plots):
                plot.visible = n in steps
                if n in by_n:
                    plot.data = curves(by_n[n])
            self.gui_status.content = text.train_status(scenario, statuses, trainer.paused())
