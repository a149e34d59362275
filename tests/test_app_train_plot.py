"""The Train tab's curves (learch_app.tabs.train): axis titles, room for the top tick, and a plot
made only once its N has a curve (a plot made hidden stayed empty until a reload)."""

from __future__ import annotations

from learch_app.tabs.train import CURVES, _add_plot


class RecordingGui:
    def __init__(self):
        self.calls = []

    def add_uplot(self, **kwargs):
        self.calls.append(kwargs)
        return kwargs


def test_curves_have_axis_titles_and_room_for_the_top_tick():
    gui = RecordingGui()
    plot = _add_plot(gui, 5, order=3.5)
    x_axis, y_axis = plot["axes"]
    assert x_axis["label"] == "iteration" and y_axis["label"] == "error"
    top, right, bottom, left = plot["padding"]
    assert top >= 10  # the tick label "1" at the top of the y axis is not cut off
    assert plot["scales"]["y"]["range"] == (0.0, 1.0)
    assert [s["label"] for s in plot["series"][1:]] == [label for label, _ in CURVES]
    assert plot["order"] == 3.5 and "visible" not in plot  # made when shown, never hidden
