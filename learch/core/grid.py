"""Shortest paths over the static map: the one breadth-first search of the library.

Used by the geodesic goal feature (DESIGN §2, "a geodesic option is welcome"), the scripted
demonstrator's bound on the ticks left (:mod:`learch.expert.tables`) and the experiments.
Moving agents are ignored: distances are over free cells, 4-neighbour moves.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

import numpy as np

from learch.core.scenario import Scenario
from learch.core.world import DELTAS, Position

UNREACHABLE = np.iinfo(np.int32).max
"""Distance of a cell from which the target cannot be reached."""

_NEIGHBOURS = ((0, 1), (-1, 0), (1, 0), (0, -1))


def geodesic_distances(scenario: Scenario, target: Position,
                       commands: Iterable[str] | None = None) -> np.ndarray:
    """Steps from every cell to ``target`` over free cells, int64 shape (H, W) indexed [y, x].

    ``commands`` restricts the moves (e.g. a scenario's robot commands: the 3x8 world has no
    ``down``, so a cell above ``target`` may be unreachable from it); ``None`` allows all four.
    Cells that cannot reach ``target`` (and static obstacles) hold :data:`UNREACHABLE`.
    """
    if commands is None:
        backwards = _NEIGHBOURS  # symmetric: every move has its reverse
    else:
        # A cell reaches ``here`` by ``command`` when it lies one step against that command.
        backwards = tuple((-DELTAS[c][0], -DELTAS[c][1]) for c in commands if c != "stop")
    distances = np.full((scenario.height, scenario.width), UNREACHABLE, dtype=np.int64)
    distances[target[1], target[0]] = 0
    queue = deque([target])
    while queue:
        x, y = queue.popleft()
        here = distances[y, x]
        for dx, dy in backwards:
            nx, ny = x + dx, y + dy
            if scenario.is_free((nx, ny)) and distances[ny, nx] == UNREACHABLE:
                distances[ny, nx] = here + 1
                queue.append((nx, ny))
    return distances
