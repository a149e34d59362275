"""The grid world (docs/design.md §1), continued from tests/test_world.py: collisions and the
agents' motion models (script, ahead, yielding, respawning)."""

from __future__ import annotations

import pytest

from learch.core.world import agents_depend_on_robot, initial_world, rollout, step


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
