"""The map's geometry in learch/core/grid.py: the one breadth-first search of the library
(docs/design.md §2) against a brute force that shares none of its code (relax ``d(c) = 1 + min
d(c moved by a command)`` over every cell until nothing changes), and the one padded static map
(docs/design.md §1) against the design's rule read cell by cell."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from learch.core.grid import (
    UNREACHABLE, backward_moves, bfs_distances, geodesic_distances, padded_static,
)
from learch.core.scenario import bundled_names, load_scenario
from learch.core.world import DELTAS
from learch.learn.route import route_distances

LIBRARY = Path(__file__).resolve().parents[1] / "learch"
MOVES = ("up", "left", "right", "down")


def brute_force(open_cells: np.ndarray, target, commands=MOVES) -> np.ndarray:
    """Fewest commands from each open cell to ``target``, moving forward only onto open cells
    (or the target), by repeated relaxation; :data:`UNREACHABLE` where none reaches it."""
    height, width = open_cells.shape
    d = np.full((height, width), UNREACHABLE, dtype=np.int64)
    d[target[1], target[0]] = 0
    changed = True
    while changed:
        changed = False
        for y in range(height):
            for x in range(width):
                if (x, y) == tuple(target) or not open_cells[y, x]:
                    continue
                for command in commands:
                    nx, ny = x + DELTAS[command][0], y + DELTAS[command][1]
                    if 0 <= nx < width and 0 <= ny < height and d[ny, nx] < UNREACHABLE \
                            and (open_cells[ny, nx] or (nx, ny) == tuple(target)) \
                            and d[ny, nx] + 1 < d[y, x]:
                        d[y, x] = d[ny, nx] + 1
                        changed = True
    return d


def random_grids(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        height, width = int(rng.integers(1, 9)), int(rng.integers(1, 9))
        open_cells = rng.random((height, width)) < rng.uniform(0.4, 0.95)
        target = (int(rng.integers(width)), int(rng.integers(height)))
        commands = tuple(c for c in MOVES if rng.random() < 0.8)
        yield open_cells, target, commands


@pytest.mark.parametrize("seed", range(4))
def test_bfs_is_the_brute_force_on_random_grids(seed):
    unreachable = reached = 0
    for open_cells, target, commands in random_grids(60, seed):
        got = bfs_distances(open_cells, target, backward_moves(commands))
        want = brute_force(open_cells, target, commands)
        assert got.dtype == np.int64 and got.shape == open_cells.shape
        assert np.array_equal(got, want), (open_cells.astype(int), target, commands, got, want)
        unreachable += int((got == UNREACHABLE).sum())
        reached += int(((got > 0) & (got < UNREACHABLE)).sum())
    assert unreachable > 0 and reached > 0  # both kinds of cell were checked


@pytest.mark.parametrize("name", bundled_names())
def test_geodesic_distances_are_the_brute_force_on_bundled_worlds(name):
    scenario = load_scenario(name)
    for target in scenario.waypoints:
        for commands in (None, scenario.commands):
            want = brute_force(~scenario.obstacles, target,
                               MOVES if commands is None else [c for c in commands if c != "stop"])
            assert np.array_equal(geodesic_distances(scenario, target, commands), want)


@pytest.mark.parametrize("seed", range(2))
def test_route_distances_go_around_blocked_cells_as_the_brute_force_does(seed):
    rng = np.random.default_rng(seed + 100)
    behind = 0
    for free, target, _ in random_grids(60, seed + 10):
        height, width = free.shape
        free[target[1], target[0]] = True
        cells = [(x, y) for y in range(height) for x in range(width) if (x, y) != target]
        blocked = frozenset(c for c in cells if rng.random() < 0.2)
        static = brute_force(free, target)
        open_cells = free.copy()
        for x, y in blocked:
            open_cells[y, x] = False
        around = brute_force(open_cells, target)
        want = np.where(around < UNREACHABLE, around, static + height * width)
        got = route_distances(free, target, blocked, static)
        assert np.array_equal(got, want)
        behind += int((around == UNREACHABLE).sum())
    assert behind > 0


def test_the_library_has_one_breadth_first_search():
    """Only learch/core/grid.py walks a queue of cells to compute distances."""
    searches = sorted(str(p.relative_to(LIBRARY)) for p in LIBRARY.rglob("*.py")
                      if "popleft" in (text := p.read_text()) and "distances" in text)
    assert searches == ["core/grid.py"]


def static_cell(scenario, x: int, y: int) -> int:
    """docs/design.md §1 for one cell: -1 a static obstacle, or off the map beyond an edge the
    scenario does not open; 0 otherwise."""
    beyond = {"left": x < 0, "right": x >= scenario.width,
              "bottom": y < 0, "top": y >= scenario.height}
    if any(off and edge not in scenario.open_edges for edge, off in beyond.items()):
        return -1
    if any(beyond.values()):
        return 0
    return -1 if scenario.obstacles[y, x] else 0


@pytest.mark.parametrize("name", ["simple-dynamic", "trap", "gateway-cut-in", "complex"])
@pytest.mark.parametrize("pad", [0, 1, 2, 10])
def test_padded_static_map_is_the_rule_cell_by_cell(name, pad):
    scenario = load_scenario(name)
    grid = padded_static(scenario, pad)
    assert grid.dtype == np.int8
    assert grid.shape == (scenario.height + 2 * pad, scenario.width + 2 * pad)
    expected = [[static_cell(scenario, x, y) for x in range(-pad, scenario.width + pad)]
                for y in range(-pad, scenario.height + pad)]
    assert grid.tolist() == expected


def test_open_edges_leave_the_padding_free(scenario_from):
    scenario = scenario_from(
        """
        name: open
        map: |
          .#.
        robot: [0, 0]
        waypoints: [[2, 0]]
        horizon: 5
        open_edges: [top]
        """
    )
    grid = padded_static(scenario, 1)
    # Rows bottom to top: below the map (closed), the map, above it (open, but the corners
    # beyond the closed left and right edges are walls).
    assert grid.tolist() == [[-1, -1, -1, -1, -1], [-1, 0, -1, 0, -1], [-1, 0, 0, 0, -1]]


def test_the_library_has_one_padded_static_map():
    """Only learch/core/grid.py reads the scenario's open edges to draw the map's border: the
    other code that reads them parses them (scenario.py), prints them (render/ascii.py) or keys
    a cache by them (gym/tables.py)."""
    import ast

    readers = sorted(
        str(p.relative_to(LIBRARY)) for p in LIBRARY.rglob("*.py")
        if any(isinstance(node, ast.Attribute) and node.attr == "open_edges"
               for node in ast.walk(ast.parse(p.read_text()))))
    assert readers == ["core/grid.py", "core/scenario.py", "gym/tables.py", "render/ascii.py"]
