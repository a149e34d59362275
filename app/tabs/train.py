"""The Train tab: which N are trained, pause, train more, and the paper's three error curves
per iteration for each model (docs/design.md §3, §6), redrawn as the trainer publishes; each model's
teacher ticks (the commands a teacher drove in the demonstrations it learned from, docs/design.md §8)
and its learning curve against them (:func:`teacher_curve`).

A plot is created the first time its N is trained, not hidden from the start: a uPlot chart
created hidden has no size, and stayed empty when shown until the page was reloaded.

The N boxes and the pause box are :class:`ServerBoxes`: a click is the value the box had when
its message arrived, and a redraw leaves alone a box whose click the server has not applied yet
(issue 18, found in CI: the redraw for one click reset a box clicked meanwhile, and the reset,
a server-side write, ran the box's handler again as if the person had clicked)."""

from __future__ import annotations

import threading
from typing import Callable, Hashable, Mapping

import numpy as np
import viser
import viser.uplot

from learch_app import text
from learch_app.frames import Picture, train_picture
from learch_app.policies import learch_key
from learch_app.slots import SlotStatus
from learch_app.tabs.base import ActivityTab, Page

STEPS = range(1, 6)
"""The N the page offers."""
CURVES = (
    ("classifier training error", "#1f77b4"),
    ("error with loss", "#d62728"),
    ("error without loss", "#2ca02c"),
)
CURVE_FIELDS = ("classifier_error", "error_with_loss", "error_without_loss")
TEACHER_COLOURS = ("#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
"""The colour of each N's line in the plot against teacher ticks."""


def joined_ticks(status: SlotStatus, entries, weight, instances) -> list[int]:
    """The teacher ticks the model had learned from at each record of its history.

    The trainer gives a model the scenario's demonstrations in the order they were saved
    (``entries``, oldest first), a correction as ``weight(demo)`` copies, and each record
    holds the model's instance count: a record's teacher ticks are those of the longest run
    of first demonstrations whose instances (``instances(demo)`` per copy) it holds."""
    bounds, ticks, total_i, total_t = [0], [0], 0, 0
    for entry in entries:
        total_i += weight(entry.demo) * instances(entry.demo)
        total_t += entry.demo.teacher_ticks
        bounds.append(total_i)
        ticks.append(total_t)
    out = []
    for record in status.history:
        held = int(record.get("n_instances") or 0)
        k = max(i for i, b in enumerate(bounds) if b <= held)
        out.append(ticks[k])
    return out


def teacher_curve(statuses, ticks_of) -> tuple[np.ndarray, ...]:
    """The plot against teacher ticks: x = teacher ticks learned from, one column per model:
    its error without loss (the paper's policy-vs-demonstration error) after the last
    iteration at that many ticks (NaN before its first)."""
    per = []
    for status in statuses:
        ticks = ticks_of(status)
        last: dict[int, float] = {}
        for t, record in zip(ticks, status.history):
            value = record.get("error_without_loss")
            if value is not None:
                last[t] = float(value)
        per.append(last)
    xs = sorted({t for last in per for t in last})
    x = np.asarray(xs, dtype=float)
    return (x, *(np.asarray([last.get(t, np.nan) for t in xs], dtype=float) for last in per))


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


class ServerBoxes:
    """Checkboxes that show the server's state (docs/design.md §6) and that the person clicks.

    viser sets a box's value when the browser's message arrives, then queues its handler on the
    page's input thread; a server-side write of the value runs the same handler (with no
    client) and reaches the browser. So each box here:

    - takes a click as the value the box had when its message arrived (its handler may run
      later, after other messages changed the box), and ignores the server's own writes;
    - counts the clicks that arrived and are not yet applied (``apply(key, value)`` on the
      input thread, then ``redraw()``): :meth:`show` writes only the boxes with none, and
      only those that still hold what the server last showed or took (a box holding anything
      else has a click whose handler has not run yet);
    - writes a value only when it differs from the box's (viser skips equal values too).
    """

    def __init__(self, page: Page, boxes: Mapping[Hashable, object],
                 apply: Callable[[Hashable, bool], None], redraw: Callable[[], None]):
        self.boxes = dict(boxes)
        self._apply, self._redraw = apply, redraw
        self._counting = threading.Lock()
        """Its own (no episode lock): the counts and values below, read and written by viser's
        event loop, the input thread and the ticker."""
        self._arrived = {key: 0 for key in self.boxes}
        """Clicks of each box that arrived and are not yet applied."""
        self._shown = {key: bool(box.value) for key, box in self.boxes.items()}
        """What each box held when the server last wrote it or took a click of it."""
        queued = page.ordered(self._applied)
        for key, box in self.boxes.items():
            @box.on_update
            async def _(event, key=key, box=box) -> None:  # on viser's event loop
                if event.client is None:  # the server's own write (a redraw), no click
                    return
                with self._counting:
                    value = bool(box.value)
                    self._arrived[key] += 1
                    self._shown[key] = value
                await queued((key, value))

    def _applied(self, click) -> None:
        key, value = click
        try:
            self._apply(key, value)
        finally:
            with self._counting:
                self._arrived[key] -= 1
        self._redraw()  # the box applied: shown again from the server's state

    def show(self, values: Mapping[Hashable, bool]) -> None:
        """Set the boxes to the server's state, except those with a click not yet applied
        (their own redraw follows it)."""
        with self._counting:
            for key, value in values.items():
                box = self.boxes[key]
                if self._arrived[key] or bool(box.value) != self._shown[key]:
                    continue
                self._shown[key] = bool(value)
                if bool(box.value) != bool(value):
                    box.value = bool(value)


class TrainTab(ActivityTab):
    """Handles of the Train tab, wired to the session's training methods."""

    label = "Train"

    @classmethod
    def build(cls, page: Page, section, built) -> "TrainTab":
        """The models of the scenario Demonstrate starts with."""
        return cls(page, section, page.session.demonstrate.view().scenario.name)

    def __init__(self, page: Page, section, scenario: str):
        self.page = page
        self.session = page.session
        self.section = section
        steps = self.session.training_steps()
        gui = page.client.gui
        with section:
            self.gui_scenario = gui.add_dropdown("Models of", page.state.scenario_names(),
                                                 initial_value=scenario)
            self.gui_steps = tuple(gui.add_checkbox(f"N={n}", n in steps) for n in STEPS)
            self.gui_pause = gui.add_checkbox("Pause training", False)
            self.gui_more = gui.add_button("Train more", icon=viser.Icon.PLAYER_PLAY)
            self.gui_status = gui.add_markdown("")
            self.gui_costs = gui.add_markdown("")
        self.gui_plots: dict[int, object] = {}
        """The plot of each N trained so far on this page, created when first needed."""
        self.gui_teacher = None
        """The plot against teacher ticks (one line per N), created with the first model."""
        self._instances: dict[tuple, int] = {}
        self.version = -1
        """The trainer version last drawn."""
        self.on_picture = lambda: None
        """Called after each redraw: the scene shows this tab's picture if it is shown."""
        self._pictured: tuple = ()
        self._wire()

    def _wire(self) -> None:
        page, session = self.page, self.session
        self.boxes = ServerBoxes(page, {**dict(zip(STEPS, self.gui_steps)),
                                        "pause": self.gui_pause}, self._clicked, self.draw)

        @self.gui_more.on_click
        @page.ordered
        def _(_) -> None:
            session.train_more(self.gui_scenario.value)
            self.draw()

        @self.gui_scenario.on_update
        @page.ordered
        def _(_) -> None:
            self.draw()

    def _clicked(self, key, value: bool) -> None:
        """A click of an N box (``key`` the N) or of the pause box, on the input thread: it
        changes the server's state only where it differs (a box set to what is already in
        force does nothing); unticking the last N is refused with a message (the redraw that
        follows puts the box back on)."""
        session = self.session
        if key == "pause":
            if value != session.training_paused():
                session.pause_training(value)
        else:
            steps = set(session.training_steps())
            wanted = steps | {key} if value else steps - {key}
            if not wanted:
                self.page.notify("Refused", text.LAST_STEP_REFUSED, color="red")
            elif wanted != steps:
                self.page.attempt(session.set_training_steps, sorted(wanted))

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

    def _ticks_of(self, scenario: str):
        """``status -> teacher ticks at each of its records`` (instances cached per file)."""
        entries = self.page.state.entries(scenario)
        from learch.learn.training_set import demonstration_instances

        def ticks(status: SlotStatus) -> list[int]:
            def instances(demo, n=status.n) -> int:
                key = (id(demo), n)
                if key not in self._instances:
                    self._instances[key] = len(demonstration_instances(demo, n))
                return self._instances[key]
            return joined_ticks(status, entries, self.session.training_weight, instances)
        return ticks

    def _draw_teacher(self, shown: list[SlotStatus], ticks_of) -> dict[int, int]:
        """The plot against teacher ticks; returns each model's teacher ticks."""
        learned = {s.n: (ticks_of(s) or [0])[-1] for s in shown}
        if not shown:
            if self.gui_teacher is not None:
                self.gui_teacher.visible = False
            return learned
        data = teacher_curve(shown, ticks_of)
        series = (viser.uplot.Series(label="teacher ticks"),
                  *(viser.uplot.Series(label=f"N={s.n}", stroke=TEACHER_COLOURS[(s.n - 1) % 5],
                                       width=2) for s in shown))
        if self.gui_teacher is not None and self._teacher_lines != len(series):
            self.gui_teacher.remove()  # another set of N: a plot with other lines
            self.gui_teacher = None
        if self.gui_teacher is None:
            self._teacher_lines = len(series)
            with self.section:
                self.gui_teacher = self.page.client.gui.add_uplot(
                    data=data, series=series,
                    title="error without loss against the teacher's ticks learned from",
                    scales={"x": viser.uplot.Scale(time=False, auto=True),
                            "y": viser.uplot.Scale(range=(0.0, 1.0))},
                    axes=(viser.uplot.Axis(label="teacher ticks", size=36, labelSize=18),
                          viser.uplot.Axis(label="error", size=44, labelSize=18)),
                    legend=viser.uplot.Legend(show=True), aspect=2.0,
                    padding=(14, 12, 0, 0), order=float(self.gui_status.order) + 0.05)
        self.gui_teacher.visible = True
        self.gui_teacher.data = data
        return learned

    def picture(self) -> Picture | None:
        """The plan of every trained model at the start of the scenario picked (``None``
        before the first model)."""
        state = self.page.state
        scenario = state.scenario(self.gui_scenario.value)
        models = [(f"LEARCH N={n}", state.policy(scenario.name, learch_key(n)))
                  for n in self.session.training_steps()]
        models = [(label, policy) for label, policy in models if policy is not None]
        if not models:
            return None
        picture = train_picture(scenario, models)
        costs = text.plans_table([text.plan_costs(t.label, t.plans[0]) for t in picture.tracks])
        if costs != self.gui_costs.content:
            with self.page.drawing():
                self.gui_costs.content = costs
        return picture

    def models_changed(self) -> bool:
        self.draw()
        return False

    def draw(self) -> None:
        session = self.session
        with self.page.drawing():
            self.version = session.training_version()
            scenario = self.gui_scenario.value
            statuses = session.training_status(scenario)
            steps = session.training_steps()
            paused = session.training_paused()
            self.boxes.show({**{n: n in steps for n in STEPS}, "pause": paused})
            by_n = {s.n: s for s in statuses}
            shown = [by_n[n] for n in STEPS if n in steps and n in by_n and by_n[n].history]
            learned = self._draw_teacher(shown, self._ticks_of(scenario))
            for n in STEPS:
                if n in steps and n in by_n:
                    data = curves(by_n[n])
                    plot = self._plot(n, data)
                    plot.visible = True
                    plot.data = data
                elif n in self.gui_plots:
                    self.gui_plots[n].visible = False
            self.gui_status.content = text.train_status(scenario, statuses, paused, learned)
        shown = (scenario, tuple(id(self.page.state.policy(scenario, learch_key(n)))
                                 for n in steps))
        if shown != self._pictured:  # a new snapshot, not every iteration's curve point
            self._pictured = shown
            self.on_picture()
