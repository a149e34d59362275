"""The grid world (docs/design.md §1): invariants on random worlds, collisions, motion models."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from learch.core.errors import UserError
from learch.core.scenario import AgentSpec, AheadMotion, Scenario, ScriptMotion
from learch.core.world import (
    COMMANDS,
    LETTERS,
    InvalidCommand,
    InvalidStart,
    initial_world,
    moved,
    rollout,
    step,
    valid_commands,
)

# --------------------------------------------------------------------------------------------
# Random worlds


@st.composite
def scenarios(draw) -> Scenario:
    """A small random scenario: obstacles, a robot start, 1-3 waypoints, 0-4 agents of both kinds.

    Built directly (not through the loader), so scripted agents may meet: the world must keep
    its invariants for any scenario, not only for the files the loader accepts.
    """
    width = draw(st.integers(2, 6))
    height = draw(st.integers(2, 6))
    obstacles = np.array(
        draw(st.lists(st.booleans(), min_size=width * height, max_size=width * height)),
        dtype=bool,
    ).reshape(height, width)
    free = [(x, y) for y in range(height) for x in range(width) if not obstacles[y, x]]
    if len(free) < 2:
        obstacles[:] = False
        free = [(x, y) for y in range(height) for x in range(width)]
    start = draw(st.sampled_from(free))
    waypoints = [draw(st.sampled_from([c for c in free if c != start]))]
    for _ in range(draw(st.integers(0, 2))):
        waypoints.append(draw(st.sampled_from([c for c in free if c != waypoints[-1]])))
    horizon = draw(st.integers(1, 15))
    agents = []
    taken = {start}
    for i in range(draw(st.integers(0, 4))):
        cells = [c for c in free if c not in taken]
        if not cells:
            break
        position = draw(st.sampled_from(cells))
        taken.add(position)
        if draw(st.booleans()):
            moves, cell = [], position
            for _ in range(draw(st.integers(0, 8))):
                options = [
                    letter for letter, command in LETTERS.items()
                    if moved(cell, command) in free
                ]
                letter = draw(st.sampled_from(options))
                moves.append(letter)
                cell = moved(cell, LETTERS[letter])
            # A looping script stays on free cells only if it comes back to its start.
            loop = draw(st.booleans()) and cell == position
            motion = ScriptMotion("".join(moves), loop=loop)
        else:
            motion = AheadMotion(
                direction=draw(st.sampled_from(["up", "left", "right", "down"])),
                period=draw(st.integers(1, 3)),
                phase=draw(st.integers(0, 2)),
                yields=draw(st.booleans()),
                respawn=draw(st.booleans()),
            )
        agents.append(AgentSpec(f"a{i}", position, motion))
    commands = tuple(c for c in COMMANDS if c == "stop" or draw(st.booleans()))
    return Scenario(
        name="random", description="", obstacles=obstacles, starts=(start,),
        waypoints=tuple(waypoints), agents=tuple(agents), commands=commands,
        open_edges=frozenset(), horizon=horizon,
    )


@st.composite
def episodes(draw):
    """A random scenario and the worlds of a random valid command sequence on it."""
    scenario = draw(scenarios())
    world = initial_world(scenario)
    worlds, commands = [world], []
    for _ in range(draw(st.integers(0, scenario.horizon + 3))):
        command = draw(st.sampled_from(valid_commands(worlds[-1])))
        commands.append(command)
        worlds.append(step(worlds[-1], command))
    return scenario, commands, worlds


PROPERTY = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@PROPERTY
@given(episodes())
def test_robot_never_stands_in_an_obstacle_and_agents_stay_on_free_cells(episode):
    scenario, _, worlds = episode
    for world in worlds:
        assert scenario.is_free(world.robot)
        for agent in world.agents:
            assert scenario.is_free(agent.position)


@PROPERTY
@given(episodes())
def test_tick_grows_by_one_and_last_command_is_recorded(episode):
    _, commands, worlds = episode
    assert worlds[0].tick == 0 and worlds[0].last_command is None
    for before, command, after in zip(worlds, commands, worlds[1:]):
        assert after.tick == before.tick + 1
        assert after.last_command == command
        assert after.robot == moved(before.robot, command)


@PROPERTY
@given(episodes())
def test_step_mutates_nothing(episode):
    scenario, commands, worlds = episode
    obstacles = scenario.obstacles.copy()
    snapshots = [
        (w.tick, w.robot, w.agents, w.waypoint_index, w.collisions, w.collided, w.last_command)
        for w in worlds
    ]
    for world, command in zip(worlds, commands):
        step(world, command)
        for other in COMMANDS:
            if other in valid_commands(world):
                step(world, other)
    assert [
        (w.tick, w.robot, w.agents, w.waypoint_index, w.collisions, w.collided, w.last_command)
        for w in worlds
    ] == snapshots
    assert np.array_equal(scenario.obstacles, obstacles)


@PROPERTY
@given(episodes())
def test_replay_is_deterministic(episode):
    scenario, commands, worlds = episode
    again = rollout(initial_world(scenario), commands)
    assert again == worlds
    assert [w.collisions for w in again] == [w.collisions for w in worlds]
    assert [hash(w) for w in again] == [hash(w) for w in worlds]


@PROPERTY
@given(episodes())
def test_waypoints_advance_in_order(episode):
    scenario, _, worlds = episode
    for before, after in zip(worlds, worlds[1:]):
        if before.done:
            assert after.done and after.robot == before.robot
            continue
        reached = after.robot == scenario.waypoints[before.waypoint_index]
        assert after.waypoint_index == before.waypoint_index + int(reached)
        assert after.active_waypoint == (
            None if after.done else scenario.waypoints[after.waypoint_index]
        )


@PROPERTY
@given(episodes())
def test_only_stop_after_the_last_waypoint_and_invalid_commands_raise(episode):
    scenario, _, worlds = episode
    for world in worlds:
        valid = valid_commands(world)
        if world.done:
            assert valid == ("stop",)
        else:
            assert "stop" in valid
            assert all(scenario.is_free(moved(world.robot, c)) for c in valid)
            assert list(valid) == [c for c in COMMANDS if c in valid]
        for command in COMMANDS:
            if command not in valid:
                with pytest.raises(InvalidCommand):
                    step(world, command)


@PROPERTY
@given(episodes())
def test_collisions_are_same_cell_or_swap_and_are_counted(episode):
    _, _, worlds = episode
    for before, after in zip(worlds, worlds[1:]):
        expected = tuple(
            i for i, (a, b) in enumerate(zip(before.agents, after.agents))
            if b.position == after.robot
            or (a.position == after.robot and b.position == before.robot)
        )
        assert after.collided == expected
        assert after.collisions == before.collisions + len(expected)


@PROPERTY
@given(episodes())
def test_displayed_next_move_is_the_move_made_unless_the_agent_yields(episode):
    scenario, _, worlds = episode
    for before, after in zip(worlds, worlds[1:]):
        for a, b in zip(before.agents, after.agents):
            motion = scenario.agents[a.index].motion
            if motion.kind == "ahead" and motion.yields:
                continue
            if a.next_move == "stop":
                assert b.position == a.position
            elif motion.kind == "script":
                assert b.position == moved(a.position, a.next_move)
            else:  # an ahead move, possibly a respawn jump to the far side
                assert b.position in (
                    moved(a.position, a.next_move),
                    scenario.far_side(moved(a.position, a.next_move), a.next_move),
                )


@PROPERTY
@given(episodes())
def test_ahead_agents_never_share_a_cell(episode):
    scenario, _, worlds = episode
    if any(spec.motion.kind == "script" for spec in scenario.agents):
        return
    for world in worlds:
        positions = [a.position for a in world.agents]
        assert len(set(positions)) == len(positions)


# --------------------------------------------------------------------------------------------
# Starts


def test_initial_world_defaults_to_the_first_start(scenario_from):
    s = scenario_from(
        """
        map: |
          ...
          ...
        starts: [[2, 0], [0, 0]]
        waypoints: [[1, 1]]
        """
    )
    assert initial_world(s).robot == (2, 0)
    assert initial_world(s, (0, 1)).robot == (0, 1)  # any free cell may be a start


@pytest.mark.parametrize(
    "start, match",
    [((5, 0), r"start: cell \[5, 0\] is off the map"),
     ((1, 0), r"start: cell \[1, 0\] is a static obstacle"),
     ((2, 1), r"start: cell \[2, 1\] holds agent 'bob' at tick 0")],
)
def test_initial_world_refuses_a_bad_start_as_a_user_error(scenario_from, start, match):
    s = scenario_from(
        """
        map: |
          ...
          .#.
        robot: [0, 0]
        waypoints: [[0, 1]]
        agents:
          - {name: bob, start: [2, 1], motion: {type: script, moves: ""}}
        """
    )
    with pytest.raises(InvalidStart, match=match) as info:
        initial_world(s, start)
    assert isinstance(info.value, UserError)
    assert "\n" not in str(info.value)


def test_starting_on_a_waypoint_reaches_it_at_once(scenario_from):
    s = scenario_from(
        """
        map: |
          ....
        robot: [0, 0]
        waypoints: [[2, 0], [3, 0]]
        """
    )
    world = initial_world(s, (2, 0))
    assert world.waypoint_index == 1 and world.active_waypoint == (3, 0)
    world = step(world, "right")
    assert world.done and world.active_waypoint is None
    assert valid_commands(world) == ("stop",)


def test_episode_times_out_at_the_horizon(open_room):
    worlds = rollout(initial_world(open_room), ["stop"] * open_room.horizon)
    assert not any(w.timed_out for w in worlds[:-1])
    assert worlds[-1].timed_out and worlds[-1].over and not worlds[-1].done


def test_reaching_the_last_waypoint_succeeds(open_room):
    world = rollout(initial_world(open_room), ["right"] * 4 + ["up"] * 4)[-1]
    assert world.done and world.over and not world.timed_out
    assert world.tick == 8


def test_a_finished_world_only_stops_and_stays(open_room):
    """The finished-world branches of the properties above, on a world known to finish (a
    random episode need not)."""
    world = rollout(initial_world(open_room), ["right"] * 4 + ["up"] * 4)[-1]
    assert world.done and valid_commands(world) == ("stop",)
    after = step(world, "stop")
    assert after.done and after.robot == world.robot and after.waypoint_index == world.waypoint_index
    with pytest.raises(InvalidCommand):
        step(world, "up")
