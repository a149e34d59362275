"""The demonstrator's driving styles: integer costs of one tick (docs/design.md §4; paper 3.4, Figs. 4-5).

Styles (:data:`STYLES`; integer costs in :data:`STYLE_COSTS`):

``smooth``
    The paper's controlling style: keep moving in one direction. Each tick costs 1; a move
    perpendicular to the last moving direction 6 more, a reversal 10 more, a stop 1 more. A
    turn thus outweighs waiting a few ticks (on the bundled scenarios smooth changes direction
    a third less often than direct, for 2% more ticks).
``direct``
    Fewest ticks only (each tick costs 1); ties by command order.
``lining``
    Paper Fig. 5 ("a lining behavior is learned ... follow the movers ahead ... instead of
    trying to bypass"): as ``smooth``, plus 2 per tick spent moving alongside an agent heading
    the same way in a neighbouring lane and 6 per such agent overtaken; waiting directly behind
    an agent heading the robot's way costs no stop penalty. The robot joins the line early and
    follows.

A plan's value is ``collisions * COLLISION_COST + style cost``: collisions first, then style
(:func:`tick_value`, :func:`split_value`). Directions are command indices into
:data:`learch.core.world.COMMANDS`. The formula is written here once: a stop's cost
(:func:`stop_cost`), a move's (:func:`move_cost`: the tick, :func:`turn_extra`, the ``lining``
terms of :func:`pair_penalty`) and one tick's (:func:`tick_cost`), for the space-time
programme (:mod:`learch.expert.spacetime`, which evaluates them on whole arrays of cells), its
read-out (:mod:`learch.expert.tables`), the forward search and A* (:mod:`learch.expert.astar`).
"""

from __future__ import annotations

import dataclasses

from learch.core.scenario import Scenario
from learch.core.world import COMMANDS, DELTAS, DIRECTION_OF, Position

STOP = COMMANDS.index("stop")
NO_DIRECTION = STOP
"""As a *last direction*, the index of ``stop`` means "no move yet"."""
INF = 10**15
"""Value of a state from which no plan finishes in time."""
COLLISION_COST = 10**7
"""Weight of one collision in a plan's value: more than any plan's style cost."""


@dataclasses.dataclass(frozen=True)
class StyleCosts:
    """Integer costs of one tick, by what the robot does in it."""

    tick: int
    stop: int
    """Extra for a stop (``lining``: not while waiting behind an agent heading its way)."""
    turn: int
    """Extra for a move perpendicular to the last moving direction."""
    reverse: int
    """Extra for a move opposite to the last moving direction."""
    beside: int = 0
    """Extra per agent heading the robot's way in a neighbouring lane, level with it after
    the move."""
    overtake: int = 0
    """Extra per agent heading the robot's way that the robot passes in a neighbouring lane."""

    @property
    def agent_terms(self) -> bool:
        return self.beside != 0 or self.overtake != 0

    @property
    def tracks_direction(self) -> bool:
        return self.turn != 0 or self.reverse != 0 or self.agent_terms


STYLE_COSTS: dict[str, StyleCosts] = {
    "smooth": StyleCosts(tick=1, stop=1, turn=6, reverse=10),
    "direct": StyleCosts(tick=1, stop=0, turn=0, reverse=0),
    "lining": StyleCosts(tick=1, stop=1, turn=6, reverse=10, beside=2, overtake=6),
}
STYLES: tuple[str, ...] = tuple(STYLE_COSTS)


@dataclasses.dataclass(frozen=True)
class Plan:
    """The demonstrator's plan from one world to the end of the episode."""

    commands: tuple[str, ...]
    collisions: int
    """Collisions the plan incurs (0 whenever a collision-free plan exists)."""
    cost: int
    """Style cost of the plan (:data:`STYLE_COSTS`)."""
    expanded: int = 0
    """States expanded by A* (0 when read off the space-time table)."""


def tick_value(collisions, style_cost):
    """The value of a tick or a plan: its collisions first, then its style cost (integers, or
    numpy integer arrays element by element)."""
    return COLLISION_COST * collisions + style_cost


def split_value(value: int) -> tuple[int, int]:
    """``(collisions, style cost)`` of a value of :func:`tick_value`."""
    return value // COLLISION_COST, value % COLLISION_COST


def stop_cost(costs: StyleCosts, waiting=False):
    """Style cost of a stop: the tick and the stop extra, without the extra while ``waiting``
    behind an agent heading the robot's way (``lining``; a boolean, or a boolean array)."""
    return costs.tick + costs.stop - costs.stop * waiting


def move_cost(costs: StyleCosts, last: int, move: int, lining=0):
    """Style cost of moving ``move`` after last moving ``last``: the tick, the turn extra and
    the ``lining`` penalties (:func:`pair_penalty`, summed over the agents)."""
    return costs.tick + turn_extra(costs, last, move) + lining


def turn_extra(costs: StyleCosts, last: int, move: int) -> int:
    """Extra cost of moving ``move`` after last moving ``last`` (both command indices)."""
    if last == NO_DIRECTION or last == move:
        return 0
    if last + move == 4:  # up(0)/down(4) and left(1)/right(3) are opposite
        return costs.reverse
    return costs.turn


def headings(scenario: Scenario, before: tuple[Position, ...],
             after: tuple[Position, ...]) -> tuple[int | None, ...]:
    """The direction (command index) each agent heads during one tick, or ``None``.

    An ``ahead`` agent always heads its way (also while it waits); a scripted one heads the
    way it moves this tick.
    """
    result = []
    for spec, p, q in zip(scenario.agents, before, after):
        if spec.motion.kind == "ahead":
            result.append(COMMANDS.index(spec.motion.direction))
        else:
            command = DIRECTION_OF.get((q[0] - p[0], q[1] - p[1]), "stop")
            result.append(None if command == "stop" else COMMANDS.index(command))
    return tuple(result)


def pair_penalty(costs: StyleCosts, move: int, robot: Position, robot_after: Position,
                 p: Position, q: Position) -> int:
    """``lining`` penalty for one agent heading ``move`` that goes ``p -> q`` while the robot
    goes ``robot -> robot_after``. Non-zero only when ``q`` is in a lane next to the robot's,
    level with ``robot_after`` or one cell behind it."""
    if abs(q[0] - p[0]) + abs(q[1] - p[1]) > 1:
        return 0  # a respawn jump
    dx, dy = DELTAS[COMMANDS[move]]
    along_after = (q[0] - robot_after[0]) * dx + (q[1] - robot_after[1]) * dy
    side_after = abs((q[0] - robot_after[0]) * dy - (q[1] - robot_after[1]) * dx)
    if side_after != 1:
        return 0
    penalty = costs.beside if along_after == 0 else 0
    along_before = (p[0] - robot[0]) * dx + (p[1] - robot[1]) * dy
    side_before = abs((p[0] - robot[0]) * dy - (p[1] - robot[1]) * dx)
    if along_before >= 0 and along_after < 0 and side_before <= 1:
        penalty += costs.overtake
    return penalty


def tick_cost(costs: StyleCosts, last: int, move: int, robot: Position, robot_after: Position,
              before: tuple[Position, ...], after: tuple[Position, ...],
              agent_headings: tuple[int | None, ...]) -> int:
    """Style cost of one tick: ``move`` (a command index) from ``robot`` after ``last``."""
    if move == STOP:
        waiting = False
        if costs.agent_terms and last != NO_DIRECTION:
            dx, dy = DELTAS[COMMANDS[last]]
            lead = (robot[0] + dx, robot[1] + dy)
            waiting = any(h == last and q == lead for q, h in zip(after, agent_headings))
        return stop_cost(costs, waiting)
    lining = 0
    if costs.agent_terms:
        for p, q, h in zip(before, after, agent_headings):
            if h == move:
                lining += pair_penalty(costs, move, robot, robot_after, p, q)
    return move_cost(costs, last, move, lining)
