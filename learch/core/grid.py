"""Shortest paths over the static map: the one breadth-first search of the library.

Used by the geodesic goal feature (DESIGN §2, "a geodesic option is welcome"), the scripted
demonstrator's bounds and the experiments. Moving agents are ignored: distances are over free
cells, 4-neighbour moves.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from learch.core.scenario import Scenario
from learch.core.world import Position

UNREACHABLE = np.iinfo(np.int32).max
"""Distance of a cell from which the target cannot be reached."""

_NEIGHBOURS = ((0, 1), (-1, 0), (1, 0), (0, -1))


def geodesic_distances(scenario: Scenario, target: Position) -> np.ndarray:
    """Steps from every cell to ``target`` over free cells, int64 shape (H, W) indexed [y, x].

    Cells that cannot reach ``target`` (and static obstacles) hold :data:`UNREACHABLE`.
    """
    distances = np.full((scenario.height, scenario.width), UNREACHABLE, dtype=np.int64)
    distances[target[1], target[0]] = 0
    queue = deque([target])
    while queue:
        x, y = queue.popleft()
        here = distances[y, x]
        for dx, dy in _NEIGHBOURS:
            nx, ny = x + dx, y + dy
            if scenario.is_free((nx, ny)) and distances[ny, nx] == UNREACHABLE:
                distances[ny, nx] = here + 1
                queue.append((nx, ny))
    return distances
