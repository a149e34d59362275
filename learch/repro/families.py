"""Generated families of worlds for measuring safe and adaptive navigation (docs/design.md §7).

Three families, each a pure function of a seed returning scenario YAML text (so a world can be
saved, shown and bundled like any other):

* ``random``: a 25x20 map of random blocks with 10 agents pacing back and forth on disjoint
  straight stretches, three waypoints.
* ``corridors``: 1-2-cell-wide corridors on a grid of walls, agents pacing across the
  crossings (crossing traffic), three waypoints.
* ``traps``: walls across the room whose gap on the straight line to the waypoint is held by an
  agent that never moves, with a free gap 2-5 cells to the side (paper Fig. 11), plus a few
  pacing agents in the open.

Agents are scripted, so their tracks are fixed and the scripted demonstrator plans exactly.
:func:`generate` keeps drawing from the seed until the demonstrator finishes every start
without a collision, so every world is solvable collision-free.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from learch.core.grid import UNREACHABLE, geodesic_distances
from learch.core.scenario import Scenario, parse_scenario

FAMILIES = ("random", "corridors", "traps")


@dataclasses.dataclass
class _Draft:
    """A world being drawn: obstacles indexed [y, x], y = 0 the bottom row."""

    obstacles: np.ndarray
    agents: list[tuple[tuple[int, int], str]] = dataclasses.field(default_factory=list)
    taken: set = dataclasses.field(default_factory=set)
    """Cells an agent ever stands on."""

    @property
    def height(self) -> int:
        return self.obstacles.shape[0]

    @property
    def width(self) -> int:
        return self.obstacles.shape[1]

    def free(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height and not self.obstacles[y, x]

    def add_pacer(self, cells: list[tuple[int, int]], rng: np.random.Generator) -> bool:
        """An agent pacing over a straight run of free cells (out and back, looping)."""
        if len(cells) < 2 or any(c in self.taken or not self.free(*c) for c in cells):
            return False
        (x0, y0), (x1, y1) = cells[0], cells[1]
        there, back = ("R", "L") if y0 == y1 else ("U", "D")
        k = len(cells) - 1
        moves = there * k + back * k
        phase = int(rng.integers(0, 2 * k))
        # Start ``phase`` moves into the loop: the cell those moves lead to.
        start = cells[phase] if phase <= k else cells[2 * k - phase]
        moves = moves[phase:] + moves[:phase]
        self.agents.append((start, moves))
        self.taken.update(cells)
        return True

    def add_blocker(self, cell: tuple[int, int]) -> bool:
        if cell in self.taken or not self.free(*cell):
            return False
        self.agents.append((cell, "S"))
        self.taken.add(cell)
        return True

    def to_yaml(self, name: str, description: str, starts, waypoints, horizon: int) -> str:
        rows = ["".join("#" if self.obstacles[y, x] else "." for x in range(self.width))
                for y in reversed(range(self.height))]
        lines = [f"name: {name}", f'description: "{description}"', "map: |"]
        lines += [f"  {row}" for row in rows]
        lines.append("starts: [" + ", ".join(f"[{x}, {y}]" for x, y in starts) + "]")
        lines.append("waypoints: [" + ", ".join(f"[{x}, {y}]" for x, y in waypoints) + "]")
        lines.append(f"horizon: {horizon}")
        if self.agents:
            lines.append("agents:")
        for i, ((x, y), moves) in enumerate(self.agents):
            lines.append(f"  - name: agent{i + 1}")
            lines.append(f"    start: [{x}, {y}]")
            lines.append(f"    motion: {{type: script, moves: {moves}, loop: true}}")
        return "\n".join(lines) + "\n"


def _runs(draft: _Draft, length: int, rng: np.random.Generator) -> list[tuple[int, int]] | None:
    """A random straight run of ``length`` free cells, or None."""
    for _ in range(50):
        horizontal = bool(rng.integers(0, 2))
        if horizontal:
            x, y = int(rng.integers(0, draft.width - length + 1)), int(rng.integers(0, draft.height))
            cells = [(x + i, y) for i in range(length)]
        else:
            x, y = int(rng.integers(0, draft.width)), int(rng.integers(0, draft.height - length + 1))
            cells = [(x, y + i) for i in range(length)]
        if all(draft.free(*c) and c not in draft.taken for c in cells):
            return cells
    return None


def _connected(draft: _Draft) -> None:
    """Fill every free cell outside the largest free component (so all cells reach all)."""
    free = np.argwhere(~draft.obstacles)
    seen = np.zeros_like(draft.obstacles, dtype=bool)
    best: list = []
    for y, x in free:
        if seen[y, x]:
            continue
        component, stack = [], [(int(x), int(y))]
        seen[y, x] = True
        while stack:
            cx, cy = stack.pop()
            component.append((cx, cy))
            for dx, dy in ((0, 1), (1, 0), (0, -1), (-1, 0)):
                nx, ny = cx + dx, cy + dy
                if draft.free(nx, ny) and not seen[ny, nx]:
                    seen[ny, nx] = True
                    stack.append((nx, ny))
        if len(component) > len(best):
            best = component
    keep = np.ones_like(draft.obstacles, dtype=bool)
    for x, y in best:
        keep[y, x] = False
    draft.obstacles = keep


def _pick_cells(draft: _Draft, rng: np.random.Generator, count: int, avoid: set,
                min_apart: int = 6) -> list[tuple[int, int]]:
    cells: list[tuple[int, int]] = []
    candidates = [(int(x), int(y)) for y, x in np.argwhere(~draft.obstacles)
                  if (int(x), int(y)) not in draft.taken and (int(x), int(y)) not in avoid]
    order = rng.permutation(len(candidates))
    for i in order:
        c = candidates[i]
        if all(abs(c[0] - o[0]) + abs(c[1] - o[1]) >= min_apart for o in cells):
            cells.append(c)
        if len(cells) == count:
            break
    return cells


def _random(rng: np.random.Generator) -> tuple[_Draft, list, list]:
    draft = _Draft(np.zeros((20, 25), dtype=bool))
    for _ in range(14):
        w, h = int(rng.integers(1, 5)), int(rng.integers(1, 4))
        x, y = int(rng.integers(0, 25 - w)), int(rng.integers(0, 20 - h))
        draft.obstacles[y:y + h, x:x + w] = True
    _connected(draft)
    placed = 0
    for _ in range(200):
        cells = _runs(draft, int(rng.integers(3, 7)), rng)
        if cells and draft.add_pacer(cells, rng):
            placed += 1
        if placed == 10:
            break
    waypoints = _pick_cells(draft, rng, 3, set(), min_apart=9)
    starts = _pick_cells(draft, rng, 6, set(waypoints), min_apart=4)
    return draft, starts, waypoints


def _corridors(rng: np.random.Generator) -> tuple[_Draft, list, list]:
    draft = _Draft(np.ones((20, 25), dtype=bool))
    rows = sorted(int(r) for r in rng.choice(np.arange(1, 18), size=3, replace=False))
    while any(b - a < 5 for a, b in zip(rows, rows[1:])):
        rows = sorted(int(r) for r in rng.choice(np.arange(1, 18), size=3, replace=False))
    cols = [2 + int(rng.integers(0, 3)), 11 + int(rng.integers(0, 3)), 20 + int(rng.integers(0, 3))]
    for r in rows:
        draft.obstacles[r:r + int(rng.integers(1, 3)), 1:24] = False
    for c in cols:
        draft.obstacles[1:19, c:c + int(rng.integers(1, 3))] = False
    _connected(draft)
    # Crossing traffic: pacers over the crossings, along the corridors.
    placed = 0
    for _ in range(300):
        if placed == 8:
            break
        r, c = rows[int(rng.integers(0, 3))], cols[int(rng.integers(0, 3))]
        length = int(rng.integers(3, 6))
        offset = int(rng.integers(1, length - 1))
        if rng.integers(0, 2):
            cells = [(c - offset + i, r) for i in range(length)]
        else:
            cells = [(c, r - offset + i) for i in range(length)]
        if draft.add_pacer(cells, rng):
            placed += 1
    waypoints = _pick_cells(draft, rng, 3, set(), min_apart=10)
    starts = _pick_cells(draft, rng, 6, set(waypoints), min_apart=4)
    return draft, starts, waypoints


def _traps(rng: np.random.Generator) -> tuple[_Draft, list, list]:
    width, height = 19, 16
    draft = _Draft(np.zeros((height, width), dtype=bool))
    goal_x = int(rng.integers(4, width - 4))
    walls = (10, 5)
    for wall_y in walls:
        draft.obstacles[wall_y, :] = True
        draft.obstacles[wall_y, goal_x] = False  # the straight-line gap ...
        draft.add_blocker((goal_x, wall_y))  # ... held by an agent that never moves
        side = 1 if rng.integers(0, 2) else -1
        detour = goal_x + side * int(rng.integers(2, 6))
        if not 0 <= detour < width:
            detour = goal_x - side * int(rng.integers(2, 6))
        draft.obstacles[wall_y, detour] = False
    placed = 0
    for _ in range(200):
        cells = _runs(draft, int(rng.integers(3, 6)), rng)
        if cells and all(c[1] not in (9, 10, 11, 4, 5, 6) for c in cells) and draft.add_pacer(cells, rng):
            placed += 1
        if placed == 3:
            break
    waypoints = [(goal_x, 7), (goal_x, 1)]
    starts = [(goal_x + dx, height - 1 - dy) for dx, dy in ((0, 0), (0, 1), (-1, 1), (1, 1), (-2, 0), (2, 0))
              if 0 <= goal_x + dx < width and (goal_x + dx, height - 1 - dy) not in draft.taken]
    return draft, starts, waypoints


_DRAW: dict[str, Callable] = {"random": _random, "corridors": _corridors, "traps": _traps}
_DESCRIPTIONS = {
    "random": "Random blocks, 10 agents pacing on disjoint stretches, three waypoints.",
    "corridors": "Narrow corridors with agents pacing across the crossings, three waypoints.",
    "traps": "Walls whose straight-line gap is held by a standing agent; a free gap 2-5 cells away.",
}


def _solvable(scenario: Scenario) -> bool:
    from learch.expert import Demonstrator  # noqa: PLC0415 - the check is optional work

    expert = Demonstrator(style="smooth")
    for start in scenario.starts:
        demo = expert.demonstrate(scenario, start=start)
        worlds = demo.worlds()
        if worlds[-1].collisions or not worlds[-1].done:
            return False
    return True


def generate(family: str, seed: int, name: str | None = None, check: bool = True) -> str:
    """Scenario YAML of world ``seed`` of ``family``, solvable collision-free by the expert."""
    if family not in _DRAW:
        raise ValueError(f"unknown family {family!r} (choose from {', '.join(FAMILIES)})")
    name = name or f"{family}-{seed}"
    for attempt in range(50):
        rng = np.random.default_rng([seed, attempt, FAMILIES.index(family)])
        draft, starts, waypoints = _DRAW[family](rng)
        if len(waypoints) < 2 or len(starts) < 3:
            continue
        first = geodesic_distances(parse_scenario(draft.to_yaml(name, "", starts, waypoints, 300),
                                                  source=name), waypoints[0])
        if any(first[y, x] == UNREACHABLE for x, y in starts):
            continue
        text = draft.to_yaml(name, _DESCRIPTIONS[family], starts, waypoints, horizon=300)
        scenario = parse_scenario(text, source=name)
        if not check or _solvable(scenario):
            return text
    raise RuntimeError(f"no solvable {family} world from seed {seed} in 50 attempts")
