"""Big open worlds for measuring how the demonstrator and the learner scale (DESIGN §3-4).

:func:`scale_world` draws an open ``S x S`` map (no static obstacles) from a seed with
``S // 2`` moving agents, alternately

* a *pacer*: a scripted agent walking out and back (looping) over a straight run of 3 to
  ``S // 3`` cells, the runs of different pacers disjoint (as in :mod:`learch.repro.families`);
* an ``ahead`` agent (not yielding, with ``respawn``): it crosses the map along its row or
  column, one cell every ``period`` (1 or 2) ticks, and re-enters at the far side.

No agent depends on the robot, so the demonstrator plans over space-time
(:mod:`learch.expert.tables`). Three robot starts near one corner, three waypoints at least
``S / 2`` apart (Manhattan), horizon ``8 S``. The same ``(size, seed)`` gives the same YAML
text.
"""

from __future__ import annotations

import numpy as np

from learch.core.scenario import Scenario, parse_scenario

HORIZON_PER_CELL = 8
"""The horizon is this many ticks per cell of the side."""
DIRECTIONS = ("up", "left", "right", "down")


def scale_world(size: int, seed: int = 0) -> str:
    """Scenario YAML of the open ``size x size`` world ``seed`` (see the module docstring)."""
    if size < 8:
        raise ValueError(f"size must be at least 8, got {size}")
    rng = np.random.default_rng([size, seed, 25])
    starts = [(1, 1), (2, 1), (1, 2)]
    taken: set[tuple[int, int]] = set(starts)
    agents: list[str] = []
    for i in range(size // 2):
        if i % 2 == 0:
            agents.append(_pacer(size, rng, taken))
        else:
            agents.append(_ahead(size, rng, taken))
    waypoints: list[tuple[int, int]] = []
    while len(waypoints) < 3:
        cell = (int(rng.integers(0, size)), int(rng.integers(0, size)))
        previous = waypoints[-1] if waypoints else starts[0]
        if cell not in taken and abs(cell[0] - previous[0]) + abs(cell[1] - previous[1]) >= size // 2:
            waypoints.append(cell)
    lines = [f"name: open-{size}-{seed}",
             f'description: "Open {size}x{size} world, {len(agents)} agents (seed {seed})."',
             "map: |"]
    lines += ["  " + "." * size for _ in range(size)]
    lines.append("starts: [" + ", ".join(f"[{x}, {y}]" for x, y in starts) + "]")
    lines.append("waypoints: [" + ", ".join(f"[{x}, {y}]" for x, y in waypoints) + "]")
    lines.append(f"horizon: {HORIZON_PER_CELL * size}")
    lines.append("agents:")
    lines += agents
    return "\n".join(lines) + "\n"


def load_scale_world(size: int, seed: int = 0) -> Scenario:
    """:func:`scale_world` parsed."""
    return parse_scenario(scale_world(size, seed), source=f"open-{size}-{seed}")


def _pacer(size: int, rng: np.random.Generator, taken: set) -> str:
    """A looping out-and-back script over a fresh straight run."""
    while True:
        length = int(rng.integers(3, max(4, size // 3 + 1)))
        horizontal = bool(rng.integers(0, 2))
        x, y = int(rng.integers(0, size)), int(rng.integers(0, size))
        cells = [(x + i, y) if horizontal else (x, y + i) for i in range(length)]
        if all(0 <= cx < size and 0 <= cy < size and (cx, cy) not in taken for cx, cy in cells):
            break
    taken.update(cells)
    there, back = ("R", "L") if horizontal else ("U", "D")
    k = length - 1
    phase = int(rng.integers(0, 2 * k))
    start = cells[phase] if phase <= k else cells[2 * k - phase]
    moves = (there * k + back * k)[phase:] + (there * k + back * k)[:phase]
    return (f"  - start: [{start[0]}, {start[1]}]\n"
            f"    motion: {{type: script, moves: {moves}, loop: true}}")


def _ahead(size: int, rng: np.random.Generator, taken: set) -> str:
    """A non-yielding ``ahead`` agent that respawns, on a fresh start cell."""
    while True:
        cell = (int(rng.integers(0, size)), int(rng.integers(0, size)))
        if cell not in taken:
            break
    taken.add(cell)
    direction = DIRECTIONS[int(rng.integers(0, 4))]
    period = int(rng.integers(1, 3))
    phase = int(rng.integers(0, period))
    return (f"  - start: [{cell[0]}, {cell[1]}]\n"
            f"    motion: {{type: ahead, direction: {direction}, period: {period}, "
            f"phase: {phase}, respawn: true}}")
