"""The turn-based grid world (docs/design.md §1; paper sections 3.2 and 3.4).

Conventions, used everywhere in learch-nav:

* A position is ``(x, y)``: ``x`` is the column counted left to right, ``y`` the row counted
  **bottom to top**, so ``up`` is ``+y``. Arrays over the grid are indexed ``[y, x]``.
* One tick: the robot executes one command, then every moving agent takes its move, in the
  scenario's agent order. Every move is one 4-neighbour cell or a stay.
* Moving agents never block the robot. A *collision* is the robot and an agent ending a tick in
  the same cell, or swapping cells during it; it is counted and the episode goes on.
* Following an agent closely (entering the cell it leaves in the same tick) is not a collision.

A :class:`World` is a frozen snapshot; :func:`step` returns a new one and mutates nothing.
The displayed "next move" of every agent (``Agent.next_move``) is part of the world state and
of the robot's perception. For scripted agents it is exactly the move they will make; an
``ahead`` agent that yields re-checks the robot's new cell when it moves, so its displayed move
is its intention given that the robot stays.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from learch.core.errors import UserError, short

if TYPE_CHECKING:  # pragma: no cover
    from learch.core.scenario import Scenario

Position = tuple[int, int]

COMMANDS: tuple[str, ...] = ("up", "left", "stop", "right", "down")
"""Every command, in the fixed order that also breaks ties between equal-cost choices."""

DELTAS: dict[str, Position] = {
    "up": (0, 1),
    "left": (-1, 0),
    "stop": (0, 0),
    "right": (1, 0),
    "down": (0, -1),
}
LETTERS: dict[str, str] = {"U": "up", "L": "left", "S": "stop", "R": "right", "D": "down"}
"""Move letters of agent scripts (``UUSRRD``) and their commands."""
COMMAND_LETTER: dict[str, str] = {command: letter for letter, command in LETTERS.items()}
DIRECTION_OF: dict[Position, str] = {delta: command for command, delta in DELTAS.items()}


def moved(position: Position, command: str) -> Position:
    """The cell one ``command`` away from ``position``."""
    dx, dy = DELTAS[command]
    return (position[0] + dx, position[1] + dy)


@dataclasses.dataclass(frozen=True)
class Agent:
    """A moving agent at one tick; its motion model lives in ``Scenario.agents[index]``."""

    index: int
    """Index into the scenario's agent specifications."""
    position: Position
    next_move: str
    """The move shown for this agent (a command name; ``stop`` is drawn as a square)."""


@dataclasses.dataclass(frozen=True, eq=False)
class World:
    """The grid world at one tick.

    Equality and hashing go through :meth:`key`: two worlds are equal when the robot, the
    agents, the tick, the active waypoint and the collision count agree (on the same scenario).
    """

    scenario: "Scenario" = dataclasses.field(repr=False)
    tick: int = 0
    robot: Position = (0, 0)
    agents: tuple[Agent, ...] = ()
    waypoint_index: int = 0
    """Index of the active waypoint; ``len(scenario.waypoints)`` once the last is reached."""
    collisions: int = 0
    """Collisions so far in this episode."""
    collided: tuple[int, ...] = ()
    """Indices of the agents the robot collided with during the tick that led here."""
    last_command: str | None = None
    """The robot's command of the tick that led here (``None`` at the start)."""

    def key(self) -> tuple:
        """A hashable summary of everything that decides the future of this world."""
        return (
            self.tick,
            self.robot,
            self.waypoint_index,
            tuple((a.position, a.next_move) for a in self.agents),
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, World):
            return NotImplemented
        return (
            self.scenario is other.scenario
            and self.key() == other.key()
            and self.collisions == other.collisions
            and self.collided == other.collided
        )

    def __hash__(self) -> int:
        return hash(self.key())

    @property
    def done(self) -> bool:
        """The last waypoint has been reached: the episode succeeded."""
        return self.waypoint_index >= len(self.scenario.waypoints)

    @property
    def timed_out(self) -> bool:
        """The scenario's horizon has passed without reaching the last waypoint."""
        return not self.done and self.tick >= self.scenario.horizon

    @property
    def over(self) -> bool:
        return self.done or self.timed_out

    @property
    def active_waypoint(self) -> Position | None:
        """The waypoint to reach next, or ``None`` when all are reached."""
        if self.done:
            return None
        return self.scenario.waypoints[self.waypoint_index]

    def agent_at(self, position: Position) -> Agent | None:
        for agent in self.agents:
            if agent.position == position:
                return agent
        return None


def valid_commands(world: World) -> tuple[str, ...]:
    """Commands the robot may take in ``world``, in :data:`COMMANDS` order.

    Once the last waypoint is reached only ``stop`` is valid. A command into a static obstacle
    or off the map is never valid; moving agents do not make a command invalid.
    """
    if world.done:
        return ("stop",)
    scenario = world.scenario
    return tuple(
        command
        for command in scenario.commands
        if scenario.is_free(moved(world.robot, command))
    )


class InvalidCommand(ValueError):
    """A command the robot may not take in this world."""


class InvalidStart(UserError):
    """A robot start that is off the map, in a static obstacle or on an agent's start."""


def initial_world(scenario: "Scenario", start: Position | None = None) -> World:
    """The world at tick 0 with the robot at ``start`` (default: the scenario's first start).

    ``start`` may be any free cell that no agent starts on, not only one of ``scenario.starts``;
    otherwise :class:`InvalidStart` (a :class:`~learch.core.errors.UserError`) is raised.
    """
    if start is None:
        robot = scenario.starts[0]
    else:
        robot = tuple(int(v) for v in start)
        if len(robot) != 2:
            raise InvalidStart(f"{scenario.source}: start: expected a cell [x, y], got {short(start)}")
        where = f"{scenario.source}: start: cell [{robot[0]}, {robot[1]}]"
        if not scenario.in_bounds(robot):
            raise InvalidStart(
                f"{where} is off the map (x in 0..{scenario.width - 1}, "
                f"y in 0..{scenario.height - 1})"
            )
        if not scenario.is_free(robot):
            raise InvalidStart(f"{where} is a static obstacle")
        for spec in scenario.agents:
            if spec.start == robot:
                raise InvalidStart(f"{where} holds agent {short(spec.name)} at tick 0")
    positions = tuple(spec.start for spec in scenario.agents)
    waypoint_index = _advance_waypoints(scenario, robot, 0)
    agents = _with_next_moves(scenario, 0, positions, robot)
    return World(
        scenario=scenario, tick=0, robot=robot, agents=agents, waypoint_index=waypoint_index
    )


def step(world: World, command: str) -> World:
    """The world one tick later, after the robot takes ``command`` and the agents move.

    Raises :class:`InvalidCommand` for a command not in :func:`valid_commands`.
    """
    if command not in valid_commands(world):
        raise InvalidCommand(
            f"command {command!r} is not valid at tick {world.tick} "
            f"(robot at {world.robot}; valid: {', '.join(valid_commands(world))})"
        )
    scenario = world.scenario
    robot_before = world.robot
    robot = moved(robot_before, command)
    new_positions = _move_agents(world, robot)
    collided = tuple(
        i
        for i, (agent, after) in enumerate(zip(world.agents, new_positions))
        if after == robot or (agent.position == robot and after == robot_before)
    )
    waypoint_index = _advance_waypoints(scenario, robot, world.waypoint_index)
    tick = world.tick + 1
    return World(
        scenario=scenario,
        tick=tick,
        robot=robot,
        agents=_with_next_moves(scenario, tick, new_positions, robot),
        waypoint_index=waypoint_index,
        collisions=world.collisions + len(collided),
        collided=collided,
        last_command=command,
    )


def rollout(world: World, commands) -> list[World]:
    """``[world, step(world, c0), ...]``: the worlds visited by executing ``commands``."""
    worlds = [world]
    for command in commands:
        worlds.append(step(worlds[-1], command))
    return worlds


def avoidable_at(before: World, after: World) -> int:
    """Avoidable collisions of the tick from ``before`` to ``after``
    (:mod:`learch.evaluation.episodes`, ``avoidable_collisions``).

    The new collisions of the command taken (``after.last_command``) minus the fewest new
    collisions of any valid command in ``before``, each predicted by :func:`step`.
    """
    taken = after.collisions - before.collisions
    if taken <= 0:
        return 0
    fewest = min(step(before, command).collisions - before.collisions
                 for command in valid_commands(before))
    return taken - fewest


def agents_depend_on_robot(scenario: "Scenario") -> bool:
    """Whether any agent's motion depends on the robot (an ``ahead`` agent that yields).

    When it is ``False`` the agents' positions at every tick are fixed by the scenario alone,
    which lets the learner share work between command sequences.
    """
    return any(spec.motion.kind == "ahead" and spec.motion.yields for spec in scenario.agents)


# --------------------------------------------------------------------------------------------
# Agent motion


def _advance_waypoints(scenario: "Scenario", robot: Position, index: int) -> int:
    if index < len(scenario.waypoints) and robot == scenario.waypoints[index]:
        return index + 1
    return index


def _intended_move(scenario: "Scenario", index: int, tick: int, position: Position,
                   blocked: set[Position], robot: Position) -> tuple[str, Position]:
    """The move of agent ``index`` at ``tick`` and the cell it leads to.

    ``blocked`` holds the cells other agents occupy (their current cells for agents yet to move,
    their new cells for those that have moved).
    """
    motion = scenario.agents[index].motion
    if motion.kind == "script":
        moves = motion.moves
        if not moves:
            return "stop", position
        if tick < len(moves) or motion.loop:
            command = LETTERS[moves[tick % len(moves)]]
        else:
            command = "stop"
        return command, moved(position, command)
    # "ahead": one cell in its direction every `period` ticks.
    if (tick + motion.phase) % motion.period != 0:
        return "stop", position
    target = moved(position, motion.direction)
    if not scenario.in_bounds(target):
        if not motion.respawn:
            return "stop", position
        target = scenario.far_side(target, motion.direction)
    if (
        not scenario.in_bounds(target)
        or scenario.obstacles[target[1], target[0]]
        or target in blocked
        or (motion.yields and target == robot)
    ):
        return "stop", position
    return motion.direction, target


def _move_agents(world: World, robot: Position) -> tuple[Position, ...]:
    """New agent positions for one tick; ``robot`` is the robot's cell after its own move."""
    scenario = world.scenario
    positions = [agent.position for agent in world.agents]
    occupied = set(positions)
    for i, agent in enumerate(world.agents):
        spec = scenario.agents[i]
        # ``occupied`` less this agent's cell is what blocks it (discarded first rather than
        # copied: the same set, in time linear in the number of agents).
        occupied.discard(agent.position)
        if spec.motion.kind == "script":
            target = moved(agent.position, agent.next_move)
        else:
            _, target = _intended_move(scenario, i, world.tick, agent.position, occupied, robot)
        occupied.add(target)
        positions[i] = target
    return tuple(positions)


def _with_next_moves(scenario: "Scenario", tick: int, positions: tuple[Position, ...],
                     robot: Position) -> tuple[Agent, ...]:
    """Agents at ``positions`` with the moves they intend at ``tick`` (robot assumed to stay)."""
    agents = []
    occupied = set(positions)
    for i, position in enumerate(positions):
        occupied.discard(position)  # what blocks agent i: the others' cells (as in _move_agents)
        command, target = _intended_move(scenario, i, tick, position, occupied, robot)
        if scenario.agents[i].motion.kind == "ahead" and command != "stop":
            # A respawn jump is shown as the agent's direction.
            command = scenario.agents[i].motion.direction
        occupied.add(target)
        agents.append(Agent(index=i, position=position, next_move=command))
    return tuple(agents)
