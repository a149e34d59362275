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


@pytest.mark.parametrize("speed", [8, 20, 25])
def test_the_speed_asked_is_played_when_the_ticker_passes_often_enough(speed):
    from learch_app.server import TICK_SECONDS

    replay = Replay(speed)
    ticks = played(replay, TICK_SECONDS, 10.0)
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
    assert f"**{reached:.0f}** of 30" in line and "slower" in line
    replay.play = Play.PAUSED
    assert replay.reached(105.0) is None
    assert "of 30 ticks/s" in text.rate_line(30, None)
    assert "slower" not in text.rate_line(30, 29.0)


def test_an_export_says_how_far_it_has_got(tmp_path):
    """The export calls back after every frame drawn (the page shows it: a 251-frame GIF took
    45 s with nothing shown), then encodes."""
    from app_stubs import StubTrainer
    from learch_app.episodes.compare import CompareEpisode
    from learch_app.policies import PolicyKey, PolicyKind
    from learch_app.store import AppState
    from learch_app.tabs.compare import export

    state = AppState(tmp_path / "data", trainer=StubTrainer({}))
    expert = PolicyKey(PolicyKind.DEMONSTRATOR)
    compare = CompareEpisode(state, "trap", left=expert, right=expert)
    for _ in range(4):
        compare.step()
    calls = []
    name, data, frames = export(compare.view(), ".gif", lambda k, n: calls.append((k, n)))
    assert frames == 5 and calls == [(k, 5) for k in range(1, 6)]
    assert data[:3] == b"GIF" and name.endswith(".gif")
    assert text.export_progress("GIF", 2, 5) == "Drawing frame 2 of 5 of the GIF..."
    assert "encoding" in text.export_progress("GIF", 5, 5)
