"""The scenario loader's check of scripted agents over the whole horizon (docs/scenarios.md).

A scripted agent's track is fixed by its file (paper section 3.4), so the loader replays every
script for the horizon and refuses one that leaves the map or enters an obstacle, and two
scripted agents on one cell or swapping cells at any tick. The replay is vectorised over ticks
(numpy), so its cost stays small up to :data:`learch.core.limits.MAX_HORIZON` and
:data:`learch.core.limits.MAX_AGENTS`; the first mistake (by agent, then tick, then pair) is
reported exactly as the tick-by-tick reading would.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import numpy as np

from learch.core.errors import UserError, short
from learch.core.world import DELTAS, LETTERS

if TYPE_CHECKING:  # pragma: no cover
    from learch.core.scenario import Scenario

Fail = Callable[[str, str], UserError]
"""``fail(field, message)``: the loader's one-line error."""

_DX = {letter: DELTAS[command][0] for letter, command in LETTERS.items()}
_DY = {letter: DELTAS[command][1] for letter, command in LETTERS.items()}


def check_scripts(scenario: "Scenario", fail: Fail) -> None:
    """Every script stays on free cells for the whole horizon; no two scripted agents ever
    share a cell or swap cells (the paper's agents avoid each other)."""
    tracks: dict[int, np.ndarray] = {}
    for i, spec in enumerate(scenario.agents):
        if spec.motion.kind == "script":
            tracks[i] = _track(scenario, i, fail)
    if len(tracks) > 1:
        _check_meetings(scenario, tracks, fail)


def _track(scenario: "Scenario", index: int, fail: Fail) -> np.ndarray:
    """Agent ``index``'s cells at ticks 0..horizon, shape (horizon + 1, 2) as (x, y); a finished
    script stays put."""
    spec = scenario.agents[index]
    moves, horizon = spec.motion.moves, scenario.horizon
    steps = 0 if not moves else horizon if spec.motion.loop else min(horizon, len(moves))
    letters = (moves * (steps // len(moves) + 1))[:steps] if steps else ""
    track = np.empty((horizon + 1, 2), dtype=np.int64)
    track[:] = spec.start
    if steps:
        dx = np.fromiter((_DX[c] for c in letters), dtype=np.int64, count=steps)
        dy = np.fromiter((_DY[c] for c in letters), dtype=np.int64, count=steps)
        track[1:steps + 1, 0] += np.cumsum(dx)
        track[1:steps + 1, 1] += np.cumsum(dy)
        track[steps + 1:] = track[steps]
        xs, ys = track[1:steps + 1, 0], track[1:steps + 1, 1]
        off = (xs < 0) | (xs >= scenario.width) | (ys < 0) | (ys >= scenario.height)
        blocked = np.zeros(steps, dtype=bool)
        inside = ~off
        blocked[inside] = scenario.obstacles[ys[inside], xs[inside]]
        bad = np.flatnonzero(off | blocked)
        if len(bad):
            tick = int(bad[0])
            x, y = int(xs[tick]), int(ys[tick])
            where = f"off the map to [{x}, {y}]" if off[tick] else f"into the obstacle at [{x}, {y}]"
            raise fail(f"agents[{index}].motion.moves",
                       f"move {letters[tick]!r} at tick {tick} takes agent {short(spec.name)} {where}")
    return track


def _check_meetings(scenario: "Scenario", tracks: dict[int, np.ndarray], fail: Fail) -> None:
    """No two scripted agents on one cell, or swapping cells, at any tick of the horizon."""
    indices = sorted(tracks)
    cells = np.stack([tracks[i][:, 1] * scenario.width + tracks[i][:, 0] for i in indices])
    # cells[k, t]: the cell (y * width + x) of agent indices[k] at tick t.
    ordered = np.sort(cells, axis=0)
    shared = (ordered[1:] == ordered[:-1]).any(axis=0)
    swapped = np.zeros(cells.shape[1], dtype=bool)
    before, after = cells[:, :-1], cells[:, 1:]
    moving = before != after
    if moving.any():
        n = np.int64(scenario.width * scenario.height)
        ticks = np.broadcast_to(np.arange(1, cells.shape[1], dtype=np.int64), before.shape)
        edges = (ticks * n + before) * n + after
        reverse = (ticks * n + after) * n + before
        hits = np.isin(reverse[moving], edges[moving])
        swapped[ticks[moving][hits]] = True
    bad = np.flatnonzero(shared | swapped)
    if len(bad):
        _report_meeting(scenario, indices, cells, int(bad[0]), fail)


def _report_meeting(scenario: "Scenario", indices: list[int], cells: np.ndarray, tick: int,
                    fail: Fail) -> None:
    """The first pair (in agent order) that meets at ``tick``, worded as the loader words it."""
    width = scenario.width

    def at(k: int, t: int) -> tuple[int, int]:
        return int(cells[k, t] % width), int(cells[k, t] // width)

    for a, i in enumerate(indices):
        for b in range(a + 1, len(indices)):
            j = indices[b]
            names = f"agents {short(scenario.agents[i].name)} and {short(scenario.agents[j].name)}"
            pi, pj = at(a, tick), at(b, tick)
            if pi == pj:
                raise fail(f"agents[{j}].motion.moves",
                           f"{names} both stand on [{pi[0]}, {pi[1]}] at tick {tick}")
            if tick > 0 and pi == at(b, tick - 1) and pj == at(a, tick - 1):
                raise fail(f"agents[{j}].motion.moves",
                           f"{names} swap cells [{pj[0]}, {pj[1]}] and [{pi[0]}, {pi[1]}] "
                           f"during tick {tick - 1}")
    raise AssertionError(f"no meeting found at tick {tick}")  # pragma: no cover
