"""The Compare and Correct panels list the costs of the plans the scene shows (a page without a
browser, one quickly trained model; learch_app.tabs.base.show_costs)."""

from __future__ import annotations

from pathlib import Path

from raw_clients import RawClient
from waiting import wait_for

from learch_app.frames import plans_panel
from learch_app.server import App, AppSettings
from learch_app.trainer import TrainSettings


def test_compare_and_correct_panels_list_the_plans_the_scene_shows(tmp_path: Path):
    train = TrainSettings(steps=(1,), initial_iter=2, iter_per_demo=1, batch=1)
    app = App(AppSettings(data_dir=tmp_path / "data", port=0, scenario="simple-dynamic",
                          train=train, expert_demos=1)).start()
    try:
        with RawClient(app.port):
            (client_id,) = wait_for(lambda: tuple(app.views)[:1], 30, "the client")
            view = app.views[client_id]
            wait_for(lambda: app.state.policy("simple-dynamic", _n1()) is not None, 120,
                     "the first model")
            view.session.correct.set_model(_n1())  # it drives N=5 by default
            for label in ("Compare", "Correct"):
                tab = view.tabs[label]
                tab.models_changed()
                view.show(label)
                wait_for(lambda: "first-command costs" in tab.gui_costs.content, 30, label)
                assert tab.gui_costs.content == plans_panel(tab.picture())
                assert "LEARCH N=1 plans" in tab.gui_costs.content
    finally:
        app.stop()


def _n1():
    from learch_app.policies import learch_key
    return learch_key(1)
