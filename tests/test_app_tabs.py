"""Rows of buttons hand their click handler the value each button was built with
(learch_app.tabs.base.ButtonRow), without a browser: a stand-in for viser's button group."""

from __future__ import annotations

import types

import pytest

from learch_app.tabs.base import ButtonRow, command_row, show_commands


class FakeGroup:
    def __init__(self, label, options):
        self.label, self.options, self.handlers = label, tuple(options), []

    def on_click(self, handler):
        self.handlers.append(handler)
        return handler

    def click(self, label):
        assert label in self.options, f"{label!r} is not shown"
        event = types.SimpleNamespace(target=types.SimpleNamespace(value=label))
        for handler in self.handlers:
            handler(event)


class FakeGui:
    def add_button_group(self, label, options):
        return FakeGroup(label, options)


class FakePage:
    """Runs handlers at once (the real page queues them on its input thread)."""

    @staticmethod
    def ordered(handler):
        return handler


def test_a_click_gives_the_value_of_its_button():
    calls = []
    row = ButtonRow(FakeGui(), "Replay", {"Play": "toggle", "Pause": "toggle", "Step": "step"},
                    shown=("Play", "Step"))
    row.on_click(FakePage(), calls.append)
    assert row.handle.options == ("Play", "Step")
    row.handle.click("Step")
    row.show(("Pause", "Step"))
    row.handle.click("Pause")
    assert calls == ["step", "toggle"]
    with pytest.raises(ValueError, match="not in this row"):
        row.show(("Rewind",))
    assert row.handle.options == ("Pause", "Step")


def test_command_rows_give_commands_and_show_the_scenario_s():
    given = []
    row = command_row(FakeGui(), "Command")
    row.on_click(FakePage(), given.append)
    assert row.handle.options == ("Up", "Left", "Stop", "Right", "Down")
    show_commands(row, ("up", "left", "stop", "right"))  # the 3x8 world has no 'down'
    assert row.handle.options == ("Up", "Left", "Stop", "Right")
    row.handle.click("Left")
    row.handle.click("Stop")
    assert given == ["left", "stop"]
