"""The map's geometry: the one breadth-first search and the one padded static map of the library
(docs/design.md §1-2).

:func:`bfs_distances` runs over any boolean grid of open cells; :func:`geodesic_distances` is
it over a scenario's free cells (the static map). Used by the geodesic goal feature (docs/design.md §2,
"a geodesic option is welcome"), the ``goal-route`` feature (:mod:`learch.learn.route`: free
cells less the cells of standing agents), the scripted demonstrator's bound on the ticks left
(:mod:`learch.expert.tables`), the Gymnasium environment's ``approach`` observation and the
experiments. Moving agents are ignored unless the caller closes their cells: distances are over
open cells, 4-neighbour moves.

:func:`padded_static` is the static map with a border of off-map cells, as perception sees it
(docs/design.md §1: beyond a closed edge is a wall, beyond an open edge free): the learner's
feature groups (:mod:`learch.learn.feature_groups`, padded for the rays) and the Gymnasium
environment's window (:mod:`learch.gym.perception`, padded for the window) cut it out.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

import numpy as np

from learch.core.scenario import Scenario
from learch.core.world import DELTAS, Position

UNREACHABLE = np.iinfo(np.int32).max
"""Distance of a cell from which the target cannot be reached."""

NEIGHBOURS = ((0, 1), (-1, 0), (1, 0), (0, -1))
"""The four moves as ``(dx, dy)``: up, left, right, down."""


def backward_moves(commands: Iterable[str] | None) -> tuple[tuple[int, int], ...]:
    """The ``(dx, dy)`` steps a breadth-first search from a target takes when the robot may use
    ``commands`` (``None``: all four): a cell reaches ``here`` by a command when it lies one
    step against that command."""
    if commands is None:
        return NEIGHBOURS  # symmetric: every move has its reverse
    return tuple((-DELTAS[c][0], -DELTAS[c][1]) for c in commands if c != "stop")


def bfs_distances(open_cells: np.ndarray, target: Position,
                  moves: Iterable[tuple[int, int]] = NEIGHBOURS) -> np.ndarray:
    """Steps from every cell to ``target``, int64 shape (H, W) indexed [y, x], over the cells
    where the boolean (H, W) grid ``open_cells`` is true, searching from ``target`` by
    ``moves`` (:func:`backward_moves`). ``target`` is at 0 even if it is not open; every cell
    not reached (closed cells included) holds :data:`UNREACHABLE`."""
    height, width = open_cells.shape
    open_ = open_cells.tolist()  # lists: the loop reads them cell by cell
    distances = [[UNREACHABLE] * width for _ in range(height)]
    tx, ty = target
    distances[ty][tx] = 0
    moves = tuple(moves)
    queue = deque([target])
    while queue:
        x, y = queue.popleft()
        step = distances[y][x] + 1
        for dx, dy in moves:
            nx, ny = x + dx, y + dy
            if 0 <= nx < width and 0 <= ny < height and open_[ny][nx] \
                    and distances[ny][nx] == UNREACHABLE:
                distances[ny][nx] = step
                queue.append((nx, ny))
    return np.array(distances, dtype=np.int64).reshape(height, width)


def geodesic_distances(scenario: Scenario, target: Position,
                       commands: Iterable[str] | None = None) -> np.ndarray:
    """Steps from every cell to ``target`` over free cells, int64 shape (H, W) indexed [y, x].

    ``commands`` restricts the moves (e.g. a scenario's robot commands: the 3x8 world has no
    ``down``, so a cell above ``target`` may be unreachable from it); ``None`` allows all four.
    Cells that cannot reach ``target`` (and static obstacles) hold :data:`UNREACHABLE`.
    """
    return bfs_distances(~scenario.obstacles, target, backward_moves(commands))


def padded_static(scenario: Scenario, pad: int) -> np.ndarray:
    """int8 ``(H + 2 pad, W + 2 pad)`` indexed ``[y + pad, x + pad]``: -1 for static obstacles
    and for off-map cells beyond closed edges (``Scenario.open_edges``), 0 otherwise."""
    height, width = scenario.height, scenario.width
    ys = np.arange(-pad, height + pad)[:, None]
    xs = np.arange(-pad, width + pad)[None, :]
    closed = np.zeros((height + 2 * pad, width + 2 * pad), dtype=bool)
    for edge, beyond in (("left", xs < 0), ("right", xs >= width),
                         ("bottom", ys < 0), ("top", ys >= height)):
        if edge not in scenario.open_edges:
            closed |= np.broadcast_to(beyond, closed.shape)
    grid = np.where(closed, -1, 0).astype(np.int8)
    grid[pad:pad + height, pad:pad + width] = np.where(scenario.obstacles, -1, 0)
    return grid
