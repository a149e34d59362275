"""The page's activities (learch_app.tabs.ACTIVITIES, learch_app.tabs.base.ActivityTab): each
built-in one has the interface, and a new activity needs one class and one line in the list —
the page builds its panel and its button, shows its worlds, ticks its own paced episode, and
refuses the keys there — with no change to the session, the page, frames or text."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from raw_clients import RawClient
from waiting import wait_for

import learch_app.gui
from learch.core.world import initial_world
from learch.render.movie import Track
from learch_app.errors import RefusedCommand
from learch_app.frames import Picture
from learch_app.server import App, AppSettings
from learch_app.session import Activity, Session
from learch_app.store import AppState
from learch_app.tabs import ACTIVITIES
from learch_app.tabs.base import ActivityTab
from learch_app.trainer import TrainSettings


def test_the_built_in_activities_have_one_interface_and_their_own_labels():
    labels = [a.label for a in ACTIVITIES]
    assert len(set(labels)) == len(labels) and labels[0] == Activity.DEMONSTRATE
    assert {a.value for a in Activity} <= set(labels)  # the session's names are on the page
    for activity in ACTIVITIES:
        assert issubclass(activity, ActivityTab)
        for method in ("build", "draw", "picture", "tick", "models_changed", "after_key"):
            assert callable(getattr(activity, method))
        assert activity.draw is not ActivityTab.draw and activity.picture is not ActivityTab.picture


class Ticking:
    """A paced episode of the new activity: counts its replay ticks."""

    def __init__(self):
        self.ticks, self.speed = 0, None

    def set_speed(self, speed: float) -> None:
        self.speed = speed

    def advance(self, now: float) -> bool:
        self.ticks += 1
        return True


class HelloTab(ActivityTab):
    """A new activity: one markdown line, the start of the Demonstrate scenario as its world."""

    label = "Hello"

    def __init__(self, page, section):
        self.page = page
        self.episode = Ticking()
        page.session.pace(self.label, self.episode)
        self.drawn = 0
        with section:
            self.gui_text = page.client.gui.add_markdown("hello")

    def draw(self) -> None:
        with self.page.drawing():
            self.drawn += 1
            self.gui_text.content = f"hello, {self.episode.ticks} ticks"
        self.on_picture()

    def picture(self) -> Picture:
        world = initial_world(self.page.session.demonstrate.view().scenario)
        return Picture((Track("Hello world", (world,), (), "new"),), 0)


@pytest.fixture
def app(tmp_path, monkeypatch):
    monkeypatch.setattr(learch_app.gui, "ACTIVITIES", (*ACTIVITIES, HelloTab))  # the one line
    settings = AppSettings(data_dir=tmp_path / "data", port=0, scenario="simple-dynamic",
                           expert_demos=0, train=TrainSettings(initial_iter=2, batch=2))
    app = App(settings).start()
    yield app
    app.stop()


def test_a_new_activity_is_one_class_and_one_line(app):
    with RawClient(app.port):
        (client_id,) = wait_for(lambda: tuple(app.views)[:1], 30, "the client")
        view = app.views[client_id]
        hello = view.tabs["Hello"]
        assert list(view.tabs) == [*(a.label for a in ACTIVITIES), "Hello"]
        assert "Hello" in view.gui_activity.handle.options
        assert view.sections["Hello"].visible is False
        shown = view.scene.shown
        view.show("Hello")  # what its button does
        assert view.session.visible == "Hello" and view.sections["Hello"].visible is True
        assert "● Hello" in view.gui_activity.handle.options
        assert view.scene.shown > shown
        assert view.scene.shown_marks[0].size == view.scene.shown_sizes[0]
        with pytest.raises(RefusedCommand, match="not in Hello"):
            view.session.key_command("up")
        wait_for(lambda: hello.episode.ticks >= 2 and hello.drawn >= 2, 30, "its ticks")
        assert "ticks" in hello.gui_text.content
        view.session.set_replay_speed(7.0)
        assert hello.episode.speed == 7.0


def test_a_session_paces_and_keys_the_episodes_registered(tmp_path):
    session = Session(AppState(tmp_path / "data"), "simple-dynamic")
    assert set(session.advance(0.0)) == {Activity.DEMONSTRATE, Activity.COMPARE,
                                         Activity.CORRECT}
    ticking = Ticking()
    session.pace("Hello", ticking)
    assert session.advance(1.0)["Hello"] is True and ticking.ticks == 1
    session.show("Hello")
    with pytest.raises(RefusedCommand, match="in Demonstrate and Correct, not in Hello"):
        session.key_command("up")
    session.drive_keys("Hello", session.demonstrate, lambda: "not yet")
    with pytest.raises(RefusedCommand, match="not yet"):
        session.key_undo()
    session.show("Demonstrate")
    assert session.visible is Activity.DEMONSTRATE
    assert session.key_command("up") is Activity.DEMONSTRATE


PAGE_FILES = sorted((Path(__file__).resolve().parents[1] / "app" / "tabs").glob("*.py")) + [
    Path(__file__).resolve().parents[1] / "app" / "gui.py"]


@pytest.mark.parametrize("path", PAGE_FILES, ids=lambda p: p.name)
def test_the_page_trains_through_the_session_and_sends_files_under_its_lock(path):
    """No tab reaches into the trainer (``.trainer``: the session's ``train*`` methods are
    the way), and only :meth:`Page.download` sends a file (under the page's GUI lock)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr == "trainer":
            pytest.fail(f"{path.name}:{node.lineno} reaches into the trainer")
        if isinstance(node, ast.Attribute) and node.attr == "send_file_download":
            function = _enclosing(tree, node)
            if (path.name, function) != ("base.py", "download"):
                pytest.fail(f"{path.name}:{node.lineno} sends a file outside Page.download")


def _enclosing(tree: ast.AST, target: ast.AST) -> str | None:
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and any(n is target for n in ast.walk(node)):
            return node.name
    return None
