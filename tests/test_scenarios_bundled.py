"""Contract test over every bundled scenario, and what each one is for (paper Figs. 2-11)."""

from __future__ import annotations

import numpy as np
import pytest

from learch.core.scenario import Scenario, bundled_dir, load_scenario
from learch.core.world import (
    agents_depend_on_robot,
    initial_world,
    moved,
    rollout,
    step,
    valid_commands,
)

FILES = sorted(bundled_dir().glob("*.yaml"))
REQUIRED = {
    "simple-dynamic", "simple-static", "gateway-yield", "gateway-cut-in", "complex",
    "smooth-turn", "trap", "complex-heldout-waypoints", "complex-heldout-agents",
}


def shortest_safe_ticks(scenario: Scenario, start) -> int | None:
    """Ticks of the shortest collision-free episode from ``start``, or ``None`` within the horizon.

    Breadth-first over ticks. When the agents do not depend on the robot their tracks are fixed,
    so a state is (cell, active waypoint); otherwise whole worlds are expanded.
    """
    world = initial_world(scenario, start)
    if world.done:
        return 0
    if agents_depend_on_robot(scenario):
        layer = {world.key(): world}
        for tick in range(scenario.horizon):
            following = {}
            for w in layer.values():
                for command in valid_commands(w):
                    after = step(w, command)
                    if after.collided:
                        continue
                    if after.done:
                        return tick + 1
                    following.setdefault(after.key(), after)
            layer = following
        return None
    tracks = _agent_tracks(scenario, world)
    last = len(scenario.waypoints)
    layer = {(world.robot, world.waypoint_index)}
    for tick in range(scenario.horizon):
        before, after = tracks[tick], tracks[tick + 1]
        taken = set(after)
        swaps = {(b, a) for a, b in zip(before, after) if a != b}
        following = set()
        for cell, index in layer:
            for command in scenario.commands:
                target = moved(cell, command)
                if not scenario.is_free(target) or target in taken or (cell, target) in swaps:
                    continue
                reached = index + (target == scenario.waypoints[index])
                if reached == last:
                    return tick + 1
                following.add((target, reached))
        layer = following
    return None


def _agent_tracks(scenario: Scenario, world) -> list[tuple]:
    """Agent positions at ticks 0..horizon (they do not depend on the robot here)."""
    tracks = [tuple(a.position for a in world.agents)]
    for _ in range(scenario.horizon):
        world = step(world, "stop")
        tracks.append(tuple(a.position for a in world.agents))
    return tracks


# --------------------------------------------------------------------------------------------
# Contract: every file in static_scenarios/


def test_required_scenarios_are_bundled():
    assert REQUIRED <= {path.stem for path in FILES}


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_contract(path):
    scenario = load_scenario(path.stem)
    assert scenario.name == path.stem
    assert scenario.description.strip() and "\n" not in scenario.description
    assert len(scenario.description) <= 160
    assert scenario.starts and scenario.waypoints and "stop" in scenario.commands
    agent_starts = {spec.start for spec in scenario.agents}
    for start in scenario.starts:
        assert scenario.is_free(start) and start not in agent_starts
        worlds = rollout(initial_world(scenario, start), ["stop"] * scenario.horizon)
        assert worlds[-1].tick == scenario.horizon
        assert {w.robot for w in worlds} == {start}
        assert all(scenario.is_free(a.position) for w in worlds for a in w.agents)


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_solvable_without_collisions(path):
    """Every start (the first only on large maps) has a collision-free episode in the horizon."""
    scenario = load_scenario(path)
    starts = scenario.starts if scenario.width * scenario.height <= 100 else scenario.starts[:1]
    for start in starts:
        ticks = shortest_safe_ticks(scenario, start)
        assert ticks is not None, f"{scenario.name}: no collision-free episode from {start}"
        assert ticks <= scenario.horizon * 0.6, "the horizon should leave room for a careful path"


# --------------------------------------------------------------------------------------------
# What each scenario is for


def test_simple_dynamic_is_the_paper_3x8_world():
    s = load_scenario("simple-dynamic")
    assert (s.width, s.height) == (3, 8) and not s.obstacles.any()
    assert s.commands == ("up", "left", "stop", "right")
    assert s.open_edges == {"top", "bottom"} and s.waypoints == ((1, 7),)
    assert len(s.starts) >= 3 and all(y <= 1 for _, y in s.starts)
    motions = [spec.motion for spec in s.agents]
    assert motions and all(m.kind == "ahead" and m.direction == "up" and m.respawn for m in motions)
    assert len({m.period for m in motions}) > 1  # different speeds


def test_simple_static_starts_everywhere():
    s = load_scenario("simple-static")
    assert (s.width, s.height) == (3, 8) and s.obstacles.any() and not s.agents
    assert s.commands == ("up", "left", "stop", "right") and s.waypoints == ((1, 7),)
    free = {(x, y) for y in range(8) for x in range(3) if not s.obstacles[y, x]}
    assert set(s.starts) == free - {(1, 7)}


def test_gateways_share_a_layout_and_differ_in_yielding():
    yielding, cutting = load_scenario("gateway-yield"), load_scenario("gateway-cut-in")
    assert np.array_equal(yielding.obstacles, cutting.obstacles)
    assert yielding.waypoints == cutting.waypoints and yielding.starts == cutting.starts
    assert all(spec.motion.yields for spec in yielding.agents)
    assert not any(spec.motion.yields for spec in cutting.agents)
    # one gate in a wall that spans the map
    wall_rows = [y for y in range(yielding.height) if yielding.obstacles[y].sum() == yielding.width - 1]
    assert len(wall_rows) == 1
    # mid-line agents all walk up through the gate's column
    gate_x = int(np.flatnonzero(~yielding.obstacles[wall_rows[0]])[0])
    for s in (yielding, cutting):
        assert all(spec.start[0] == gate_x and spec.motion.direction == "up" for spec in s.agents)


def test_standing_in_the_mid_line_is_safe_only_when_agents_yield():
    """Step into the mid line at any tick and stand there: the yielding line waits (Fig. 4),
    the dense line runs into the robot (Fig. 5), which must keep moving behind an agent."""
    for name, yields in (("gateway-yield", True), ("gateway-cut-in", False)):
        s = load_scenario(name)
        world = initial_world(s, (1, 1))
        for wait in range(10):
            worlds = rollout(world, ["stop"] * wait + ["right"] + ["stop"] * 3)
            if worlds[wait + 1].collisions:
                continue  # stepped onto an agent: a collision in both worlds
            assert (worlds[-1].collisions == 0) is yields, (name, wait)
        assert shortest_safe_ticks(s, (1, 1)) is not None


def test_complex_is_large_with_scripted_loops_and_waypoints():
    s = load_scenario("complex")
    assert s.width > 20 and s.height > 15
    assert len(s.agents) >= 8 and all(
        spec.motion.kind == "script" and spec.motion.loop for spec in s.agents
    )
    assert len(s.waypoints) >= 5 and len(s.starts) >= 3 and s.horizon >= 200


def test_heldout_variants_change_one_thing_each():
    base = load_scenario("complex")
    new_waypoints = load_scenario("complex-heldout-waypoints")
    new_agents = load_scenario("complex-heldout-agents")
    for s in (new_waypoints, new_agents):
        assert np.array_equal(s.obstacles, base.obstacles) and s.starts == base.starts
    assert new_waypoints.agents == base.agents and new_waypoints.waypoints != base.waypoints
    assert new_agents.waypoints == base.waypoints and new_agents.agents != base.agents
    assert len(new_agents.agents) >= 8


def test_smooth_turn_waypoint_is_up_and_right_and_reachable_straight():
    s = load_scenario("smooth-turn")
    (gx, gy), = s.waypoints
    for x, y in s.starts:
        assert gx > x and gy > y
        assert shortest_safe_ticks(s, (x, y)) == (gx - x) + (gy - y)


def test_trap_blocks_the_straight_way_and_a_greedy_robot_freezes():
    s = load_scenario("trap")
    start = s.starts[0]
    (gx, gy), = s.waypoints
    standing = [spec for spec in s.agents if set(spec.motion.moves) <= {"S"}]
    assert standing and gx == start[0] and gy < start[1]
    assert any(spec.start[0] == gx and gy < spec.start[1] < start[1] for spec in standing)

    def greedy(world):
        """Approach the waypoint (Manhattan) without a collision, else stop."""
        here = abs(world.robot[0] - gx) + abs(world.robot[1] - gy)
        for command in valid_commands(world):
            x, y = moved(world.robot, command)
            if abs(x - gx) + abs(y - gy) < here and not step(world, command).collided:
                return command
        return "stop"

    world = initial_world(s, start)
    while not world.over:
        world = step(world, greedy(world))
    assert not world.done and world.collisions == 0
    assert shortest_safe_ticks(s, start) is not None
