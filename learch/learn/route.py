"""The ``goal-route`` feature group: the goal sign around standing agents (docs/design.md §2, §7).

Like ``goal-geodesic`` (:class:`learch.learn.feature_groups.Goal`): the sign of the change of
distance to the active waypoint of the world before (+1 approaching, -1 leaving, 0 neither) and
a reached-a-waypoint bit. The distance is the shortest path around static obstacles **and** the
cells of agents standing still in the world *after* the step (their displayed next move is
``stop``): the standing blockers of a trap (paper Fig. 11), whose straight way the plain
geodesic sign keeps recommending. Cells the standing agents cut off from the waypoint (the
standing cells themselves included) get their static geodesic distance plus ``W * H``: still
ordered by the static way, but behind every cell with an open route. The waypoint itself is
never blocked (an agent standing on it cuts nothing off).

Where agents share a cell the first one is seen, as :meth:`learch.core.world.World.agent_at`
(the reference) and the agent layers (the vectorised path: ``types == 1`` with ``dx == dy == 0``)
do for every other group. Distance maps are cached per (waypoint index, standing cells), in a
bounded cache owned by the group.
"""

from __future__ import annotations

import numpy as np

from learch.core.grid import UNREACHABLE, bfs_distances
from learch.learn.feature_groups import PAD, Goal, Perception, Steps, register

ROUTE_CACHE_LIMIT = 4096
"""Distance maps kept per group; the cache starts afresh when it is full."""


def route_distances(free: np.ndarray, target: tuple[int, int], blocked: frozenset,
                    static: np.ndarray) -> np.ndarray:
    """int64 (H, W): steps to ``target`` over ``free`` cells not in ``blocked`` (the target
    never is; :func:`learch.core.grid.bfs_distances`); every other cell gets ``static + W * H``
    (``static``: the plain geodesic map)."""
    height, width = free.shape
    open_ = free.copy()
    for x, y in blocked:
        open_[y, x] = False
    distances = bfs_distances(open_, target)
    return np.where(distances != UNREACHABLE, distances, static + height * width)


@register
class GoalRoute(Goal):
    """The goal sign by the shortest route around static obstacles and standing agents."""

    name = "goal-route"
    geodesic = True

    def __init__(self, perception: Perception):
        super().__init__(perception)
        self._static_maps = self._distance_maps()
        self._free = ~self.scenario.obstacles
        self._routes: dict = {}

    def route_map(self, waypoint: int, standing: frozenset) -> np.ndarray:
        """The distance map to waypoint ``waypoint`` around the ``standing`` cells (cached)."""
        key = (waypoint, standing)
        found = self._routes.get(key)
        if found is None:
            found = route_distances(self._free, self.scenario.waypoints[waypoint], standing,
                                    self._static_maps[waypoint])
            if len(self._routes) >= ROUTE_CACHE_LIMIT:
                self._routes = {}
            self._routes[key] = found
        return found

    @staticmethod
    def standing_cells(world) -> frozenset:
        """Cells whose (first) agent shows ``stop`` in ``world``."""
        return frozenset(a.position for a in world.agents
                         if world.agent_at(a.position).next_move == "stop")

    def reference(self, before, command, after) -> list[float]:
        reached = 1.0 if after.waypoint_index > before.waypoint_index else 0.0
        if before.active_waypoint is None:
            return [0.0, reached]
        dist = self.route_map(before.waypoint_index, self.standing_cells(after))
        d0 = dist[before.robot[1], before.robot[0]]
        d1 = dist[after.robot[1], after.robot[0]]
        return [float(np.sign(int(d0) - int(d1))), reached]

    def _layer_standing(self, layer) -> frozenset:
        """The standing cells of an agent layer: an agent shown with no move (memoised on it)."""
        found = layer.tables.get(self.name)
        if found is None:
            h, w = self.scenario.height, self.scenario.width
            inside = (slice(PAD, PAD + h), slice(PAD, PAD + w))
            mask = (layer.types[inside] == 1) & (layer.dx[inside] == 0) & (layer.dy[inside] == 0)
            found = frozenset((int(x), int(y)) for y, x in np.argwhere(mask))
            layer.tables[self.name] = found
        return found

    def vectorised(self, steps: Steps) -> np.ndarray:
        count = len(self.scenario.waypoints)
        wp_before = np.asarray(steps.waypoint_before, dtype=np.int64)
        reached = (np.asarray(steps.waypoint_after) > wp_before).astype(np.int64)
        sign = np.zeros(len(wp_before), dtype=np.int64)
        active = np.flatnonzero(wp_before < count)
        if len(active):
            li = np.asarray(steps.layer_index, dtype=np.int64)[active]
            pairs, which = np.unique(np.stack([li, wp_before[active]], axis=1), axis=0,
                                     return_inverse=True)
            which = which.reshape(-1)
            bx, by = steps.robot_before[active, 0], steps.robot_before[active, 1]
            ax, ay = steps.robot_after[active, 0], steps.robot_after[active, 1]
            d0 = np.empty(len(active), dtype=np.int64)
            d1 = np.empty(len(active), dtype=np.int64)
            for k, (layer, waypoint) in enumerate(pairs.tolist()):
                dist = self.route_map(waypoint, self._layer_standing(steps.layers[layer]))
                mine = np.flatnonzero(which == k)
                d0[mine] = dist[by[mine], bx[mine]]
                d1[mine] = dist[ay[mine], ax[mine]]
            sign[active] = np.sign(d0 - d1)
        return np.stack([sign, reached], axis=1)


__all__ = ["ROUTE_CACHE_LIMIT", "GoalRoute", "route_distances"]
