"""The Train tab: which N are trained, pause, train more, and the paper's three error curves
per iteration for each model (DESIGN §3, §6), redrawn as the trainer publishes.

A plot is created the first time its N is trained, not hidden from the start: a uPlot chart
created hidden has no size, and stayed empty when shown until the page was reloaded."""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot

from app import text
from app.frames import Picture, train_picture
from app.policies import learch_key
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


def _add_plot(gui, n: int, order: float, data=None):
    empty = (np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))
    return gui.add_uplot(
        data=empty if data is None else data,
        series=(
            viser.uplot.Series(label="iteration"),
            *(viser.uplot.Series(label=label, stroke=colour, width=2)
              for label, colour in CURVES),
        ),
        title=f"N={n}: the paper's three errors per iteration",
        scales={"x": viser.uplot.Scale(time=False, auto=True),
                "y": viser.uplot.Scale(range=(0.0, 1.0))},
        axes=(viser.uplot.Axis(label="iteration", size=36, labelSize=18),
              viser.uplot.Axis(label="error", size=44, labelSize=18)),
        legend=viser.uplot.Legend(show=True),
        aspect=2.0,
        padding=(14, 12, 0, 0),
        order=order,
    )


class TrainTab:
    """Handles of the Train tab, wired to the shared trainer."""

    def __init__(self, page: Page, section, scenario: str):
        self.page = page
        self.trainer = page.state.trainer
        self.section = section
        steps = self.trainer.steps()
        gui = page.client.gui
        with section:
            self.gui_scenario = gui.add_dropdown("Models of", page.state.scenario_names(),
                                                 initial_value=scenario)
            self.gui_steps = tuple(gui.add_checkbox(f"N={n}", n in steps) for n in STEPS)
            self.gui_pause = gui.add_checkbox("Pause training", False)
            self.gui_more = gui.add_button("Train more", icon=viser.Icon.PLAYER_PLAY)
            self.gui_status = gui.add_markdown("")
        self.gui_plots: dict[int, object] = {}
        """The plot of each N trained so far on this page, created when first needed."""
        self.version = -1
        """The trainer version last drawn."""
        self.on_picture = lambda: None
        """Called after each redraw: the scene shows this tab's picture if it is shown."""
        self._pictured: tuple = ()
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

    def _order(self, n: int) -> float:
        """Plots come after the status, in the order of N, whenever each is created."""
        return float(self.gui_status.order) + n / 10

    def _plot(self, n: int, data):
        """The plot of N (created now if it is the first time N is shown)."""
        plot = self.gui_plots.get(n)
        if plot is None:
            with self.section:
                plot = _add_plot(self.page.client.gui, n, self._order(n), data)
            self.gui_plots[n] = plot
        return plot

    def picture(self) -> Picture | None:
        """The plan of every trained model at the start of the scenario picked (``None``
        before the first model)."""
        state = self.page.state
        scenario = state.scenario(self.gui_scenario.value)
        models = [(f"LEARCH N={n}", state.policy(scenario.name, learch_key(n)))
                  for n in self.trainer.steps()]
        models = [(label, policy) for label, policy in models if policy is not None]
        return train_picture(scenario, models) if models else None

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
            for n in STEPS:
                if n in steps and n in by_n:
                    data = curves(by_n[n])
                    plot = self._plot(n, data)
                    plot.visible = True
                    plot.data = data
                elif n in self.gui_plots:
                    self.gui_plots[n].visible = False
            self.gui_status.content = text.train_status(scenario, statuses, trainer.paused())
        shown = (scenario, tuple(id(self.page.state.policy(scenario, learch_key(n)))
                                 for n in steps))
        if shown != self._pictured:  # a new snapshot, not every iteration's curve point
            self._pictured = shown
            self.on_picture()
