"""Replay pacing without a browser (learch_app.episodes.common.Paced): the speed asked is the
speed played when the ticker passes often enough, and the rate reached is measured."""

from __future__ import annotations

import pytest

from learch_app.episodes.common import Paced, Play
from learch_app import text


class Replay(Paced):
    def __init__(self, speed: float):
        self.play, self.speed, self._last = Play.PLAYING, speed, 0.0


def played(replay: Replay, period: float, seconds: float, cost: float = 0.0) -> int:
    """Ticks due when a ticker passes every ``period`` seconds (plus ``cost`` per tick)."""
    now, ticks = 100.0, 0
    while now < 100.0 + seconds:
        if replay.due(now):
            ticks += 1
            now += cost
        now += period
    return ticks


@pytest.mark.parametrize("speed", [8, 20, 30])
def test_the_speed_asked_is_played_when_the_ticker_passes_often_enough(speed):
    replay = Replay(speed)
    ticks = played(replay, 0.02, 10.0)
    assert abs(ticks / 10.0 - speed) <= 0.05 * speed + 0.2, ticks
    assert replay.reached(100.0 + 10.0) == pytest.approx(speed, rel=0.08)


def test_the_old_rounding_is_gone():
    """A 40 ms ticker used to play speed 20 at 12.5 ticks/s (the 50 ms rounded up to 80)."""
    assert played(Replay(20), 0.04, 10.0) >= 190


def test_a_slow_tick_shows_the_rate_reached_and_says_why():
    replay = Replay(30)
    played(replay, 0.02, 5.0, cost=0.2)  # a tick takes 200 ms to plan and draw
    reached = replay.reached(105.0)
    assert reached is not None and 3.5 < reached < 5.5
    line = text.rate_line(30, reached)
    assert f"{reached:.1f}" in line and "longer than 1/30 s" in line
    replay.play = Play.PAUSED
    assert replay.reached(105.0) is None
    assert "asked: 30" in text.rate_line(30, None)
