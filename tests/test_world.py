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
    agents_depend_on_robot,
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


# --------------------------------------------------------------------------------------------
# Collisions


def _row(scenario_from, agents: str, robot=(0, 0), width=5, horizon=10):
    return scenario_from(
        f"""
        map: |
          {'.' * width}
          {'.' * width}
        robot: [{robot[0]}, {robot[1]}]
        waypoints: [[{width - 1}, 1]]
        horizon: {horizon}
        agents:
        {agents}
        """
    )


def test_moving_into_a_standing_agent_is_a_collision_that_does_not_block(scenario_from):
    s = _row(scenario_from, "  - {start: [1, 0], motion: {type: script, moves: S, loop: true}}")
    world = step(initial_world(s), "right")
    assert world.robot == (1, 0)
    assert world.collided == (0,) and world.collisions == 1
    world = step(world, "right")  # leaving the agent's cell is not another collision
    assert world.robot == (2, 0) and world.collided == () and world.collisions == 1


def test_an_agent_moving_onto_the_standing_robot_is_a_collision(scenario_from):
    s = _row(scenario_from, "  - {start: [1, 0], motion: {type: script, moves: L}}")
    world = step(initial_world(s), "stop")
    assert world.agents[0].position == (0, 0) == world.robot
    assert world.collisions == 1


def test_swapping_cells_is_a_collision(scenario_from):
    s = _row(scenario_from, "  - {start: [1, 0], motion: {type: script, moves: L}}")
    world = step(initial_world(s), "right")
    assert world.robot == (1, 0) and world.agents[0].position == (0, 0)
    assert world.collided == (0,) and world.collisions == 1


def test_following_into_a_vacated_cell_is_not_a_collision(scenario_from):
    s = _row(scenario_from, "  - {start: [1, 0], motion: {type: script, moves: RRR}}")
    worlds = rollout(initial_world(s), ["right"] * 3)
    assert [w.robot for w in worlds] == [(0, 0), (1, 0), (2, 0), (3, 0)]
    assert [w.agents[0].position for w in worlds] == [(1, 0), (2, 0), (3, 0), (4, 0)]
    assert worlds[-1].collisions == 0


def test_an_agent_following_the_robot_is_not_a_collision(scenario_from):
    s = _row(scenario_from, "  - {start: [1, 0], motion: {type: script, moves: RRR}}",
             robot=(2, 0))
    worlds = rollout(initial_world(s), ["right"] * 2)
    assert worlds[-1].agents[0].position == (3, 0) and worlds[-1].robot == (4, 0)
    assert worlds[-1].collisions == 0


def test_collisions_with_two_agents_in_one_tick_count_twice(scenario_from):
    s = _row(
        scenario_from,
        "  - {start: [1, 0], motion: {type: script, moves: L}}\n"
        "          - {start: [1, 1], motion: {type: script, moves: D}}",
    )
    world = step(initial_world(s), "right")
    assert world.collided == (0, 1) and world.collisions == 2


# --------------------------------------------------------------------------------------------
# Motion model: script


def test_script_without_loop_stops_when_it_ends(scenario_from):
    s = _row(scenario_from, "  - {start: [1, 1], motion: {type: script, moves: RRD}}")
    worlds = rollout(initial_world(s), ["stop"] * 5)
    assert [w.agents[0].position for w in worlds] == [
        (1, 1), (2, 1), (3, 1), (3, 0), (3, 0), (3, 0)
    ]
    assert [w.agents[0].next_move for w in worlds] == [
        "right", "right", "down", "stop", "stop", "stop"
    ]


def test_script_with_loop_repeats(scenario_from):
    s = _row(scenario_from, "  - {start: [2, 1], motion: {type: script, moves: RSL, loop: true}}")
    worlds = rollout(initial_world(s), ["stop"] * 7)
    assert [w.agents[0].position[0] for w in worlds] == [2, 3, 3, 2, 3, 3, 2, 3]


def test_empty_script_stands_still(scenario_from):
    s = _row(scenario_from, "  - {start: [2, 1], motion: {type: script, moves: ''}}")
    worlds = rollout(initial_world(s), ["stop"] * 3)
    assert {w.agents[0].position for w in worlds} == {(2, 1)}
    assert {w.agents[0].next_move for w in worlds} == {"stop"}


def test_scripted_agents_ignore_the_robot(scenario_from):
    s = _row(scenario_from, "  - {start: [2, 0], motion: {type: script, moves: LL}}",
             robot=(1, 0))
    assert not agents_depend_on_robot(s)
    world = step(initial_world(s), "stop")
    assert world.agents[0].position == (1, 0) and world.collisions == 1


# --------------------------------------------------------------------------------------------
# Motion model: ahead


def _column(scenario_from, agents: str, height=6, robot=(0, 0), extra=""):
    rows = "\n          ".join(["..."] * height)
    return scenario_from(
        f"""
        map: |
          {rows}
        robot: [{robot[0]}, {robot[1]}]
        waypoints: [[0, {height - 1}]]
        horizon: 30
        {extra}
        agents:
        {agents}
        """
    )


def test_ahead_with_period_and_phase_moves_on_its_ticks(scenario_from):
    s = _column(
        scenario_from,
        "  - {start: [1, 0], motion: {type: ahead, direction: up, period: 3, phase: 1}}",
    )
    worlds = rollout(initial_world(s), ["stop"] * 9)
    ys = [w.agents[0].position[1] for w in worlds]
    # moves during ticks t with (t + 1) % 3 == 0: t = 2, 5, 8
    assert ys == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3]
    assert [w.agents[0].next_move for w in worlds[:3]] == ["stop", "stop", "up"]


def test_ahead_waits_at_an_obstacle_and_at_the_map_edge(scenario_from):
    s = scenario_from(
        """
        map: |
          .#.
          ...
          ...
        robot: [0, 0]
        waypoints: [[0, 2]]
        agents:
          - {start: [1, 0], motion: {type: ahead, direction: up}}
          - {start: [2, 0], motion: {type: ahead, direction: up}}
        """
    )
    worlds = rollout(initial_world(s), ["stop"] * 4)
    assert worlds[-1].agents[0].position == (1, 1)  # below the obstacle
    assert worlds[-1].agents[1].position == (2, 2)  # at the top edge, no respawn
    assert worlds[-1].agents[0].next_move == "stop" and worlds[-1].agents[1].next_move == "stop"


def test_ahead_waits_behind_another_agent(scenario_from):
    s = _column(
        scenario_from,
        "  - {start: [1, 2], motion: {type: script, moves: S, loop: true}}\n"
        "          - {start: [1, 0], motion: {type: ahead, direction: up}}",
    )
    worlds = rollout(initial_world(s), ["stop"] * 4)
    assert [w.agents[1].position for w in worlds] == [(1, 0), (1, 1), (1, 1), (1, 1), (1, 1)]
    assert worlds[1].agents[1].next_move == "stop"


def test_a_line_of_ahead_agents_moves_together(scenario_from):
    s = _column(
        scenario_from,
        "  - {start: [1, 1], motion: {type: ahead, direction: up}}\n"
        "          - {start: [1, 0], motion: {type: ahead, direction: up}}",
    )
    world = step(initial_world(s), "stop")
    assert [a.position for a in world.agents] == [(1, 2), (1, 1)]


@pytest.mark.parametrize("yields, collisions, agent_y", [(True, 0, 2), (False, 1, 3)])
def test_yields_waits_for_the_robot_otherwise_collides(scenario_from, yields, collisions, agent_y):
    s = _column(
        scenario_from,
        f"  - {{start: [1, 2], motion: {{type: ahead, direction: up, yields: {str(yields).lower()}}}}}",
        robot=(0, 3),
    )
    assert agents_depend_on_robot(s) is yields
    world = step(initial_world(s), "right")  # the robot steps in front of the agent
    assert world.robot == (1, 3)
    assert world.agents[0].position == (1, agent_y)
    assert world.collisions == collisions
    if yields:
        assert world.agents[0].next_move == "stop"  # it shows that it waits for the robot
        world = step(world, "right")
        assert world.agents[0].position == (1, 3) and world.collisions == 0


def test_respawn_reenters_at_the_far_side(scenario_from):
    s = _column(
        scenario_from,
        "  - {start: [1, 4], motion: {type: ahead, direction: up, respawn: true}}",
        height=6, robot=(0, 0), extra="open_edges: [top, bottom]",
    )
    worlds = rollout(initial_world(s), ["stop"] * 3)
    assert [w.agents[0].position for w in worlds] == [(1, 4), (1, 5), (1, 0), (1, 1)]
    assert worlds[1].agents[0].next_move == "up"  # the jump is shown as its direction


def test_respawn_waits_when_the_far_side_is_taken(scenario_from):
    s = _column(
        scenario_from,
        "  - {start: [1, 5], motion: {type: ahead, direction: up, respawn: true}}\n"
        "          - {start: [1, 0], motion: {type: script, moves: SSR}}",
    )
    worlds = rollout(initial_world(s), ["stop"] * 5)
    # The blocker leaves (1, 0) during tick 2, but moves after the respawning agent (agents move
    # in the scenario's order), so the cell is free for it only from tick 3.
    assert [w.agents[0].position for w in worlds] == [
        (1, 5), (1, 5), (1, 5), (1, 5), (1, 0), (1, 1)
    ]


def test_respawn_to_the_left(scenario_from):
    s = scenario_from(
        """
        map: |
          ....
          ....
        robot: [0, 1]
        waypoints: [[3, 1]]
        agents:
          - {start: [1, 0], motion: {type: ahead, direction: left, period: 2, respawn: true}}
        """
    )
    worlds = rollout(initial_world(s), ["stop"] * 4)
    assert [w.agents[0].position for w in worlds] == [(1, 0), (0, 0), (0, 0), (3, 0), (3, 0)]
