"""Step features (docs/design.md §2): each group's values, and the vectorised path against the reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from learch.learn.command_index import index_of
from learch.learn.feature_groups import FEATURE_GROUPS, FeatureGroup, register
from learch.learn.features import (
    FEATURE_SETS,
    Featurizer,
    default_feature_set,
    feature_names,
    phi,
    step_dim,
)
from learch.core.scenario import load_scenario
from learch.core.world import COMMANDS, Agent, World, initial_world, step, valid_commands


def block(features: np.ndarray, names: list[str], prefix: str) -> list[float]:
    """The values of the features whose names start with ``prefix``."""
    return [float(v) for v, n in zip(features, names) if n.startswith(prefix)]


def value(features: np.ndarray, names: list[str], name: str) -> float:
    return float(features[names.index(name)])


CORRIDOR = """
    name: corridor
    map: |
      ...
      ...
      ...
      ...
      ..#
      ...
    robot: [1, 1]
    waypoints: [[1, 5]]
    commands: [up, left, stop, right]
    open_edges: [{edges}]
    horizon: 20
    agents:
      - name: slow
        start: [1, 4]
        motion: {{type: ahead, direction: up, period: 4}}
      - name: walker
        start: [0, 3]
        motion: {{type: script, moves: SRS}}
"""


def corridor(scenario_from, edges="top, bottom"):
    return scenario_from(CORRIDOR.format(edges=edges))


# --------------------------------------------------------------------------------------------
# Feature sets


def test_feature_sets_cover_the_papers_settings():
    for name in ("rays", "rays+control", "window", "window+control", "window+control+goal"):
        assert name in FEATURE_SETS
        assert FEATURE_SETS[name][-1] == "done"
    assert all("done" in groups for groups in FEATURE_SETS.values())


def test_default_feature_set_follows_the_world():
    assert default_feature_set(load_scenario("simple-dynamic")) == "rays+control"
    assert default_feature_set(load_scenario("complex")) == "window+control+goal-geodesic"


def test_dimensions_and_names_agree():
    scenario = load_scenario("complex")
    assert step_dim("rays", scenario) == 9 + 1
    assert step_dim("window+control+goal", scenario) == 75 + 5 + 2 + 1
    for name in FEATURE_SETS:
        names = feature_names(name, scenario)
        assert len(names) == len(set(names)) == step_dim(name, scenario)


def test_unknown_feature_set_is_refused():
    with pytest.raises(ValueError, match="unknown feature set 'nope'"):
        Featurizer(load_scenario("complex"), "nope")
    for name, problem in (("window+nope", "'nope' is not a feature group"),
                          ("window+window", "named twice"), ("window+done", "leave it out"),
                          ("", "expected group names"), ("window+", "'' is not")):
        with pytest.raises(ValueError, match=problem):
            Featurizer(load_scenario("complex"), name)
        assert name not in FEATURE_SETS


def test_feature_sets_are_read_from_their_names():
    """Every documented set is its groups joined by '+', and any other combination of
    registered groups is a feature set too, for the learners as for the featurizer."""
    for name, groups in FEATURE_SETS.items():
        assert groups == (*name.split("+"), "done")
    assert len(FEATURE_SETS) == len(set(FEATURE_SETS)) >= 16
    name = "control+window+turn"  # not documented, in an order of its own
    assert name in FEATURE_SETS and name not in list(FEATURE_SETS)
    scenario = load_scenario("complex")
    featurizer = Featurizer(scenario, name)
    assert featurizer.groups == ("control", "window", "turn", "done")
    assert featurizer.names[0] == "control.up" and featurizer.names[-1] == "done"
    from learch import Demonstrator, Learch
    from learch.learn.baseline import BehaviourCloning

    demos = [Demonstrator().demonstrate(load_scenario("simple-dynamic"), seed=0)]
    assert Learch(feature_set="rays+turn", n_iter=1).fit(demos).feature_set_ == "rays+turn"
    assert BehaviourCloning(feature_set="rays+turn").fit(demos).feature_set_ == "rays+turn"
    with pytest.raises(ValueError, match="feature_set"):
        Learch(feature_set="rays+nope", n_iter=1).fit(demos)


# --------------------------------------------------------------------------------------------
# control


def test_stop_in_the_3x8_world_is_the_papers_vector():
    scenario = load_scenario("simple-dynamic")
    world = initial_world(scenario)
    features = phi(world, "stop", step(world, "stop"), "rays+control")
    names = feature_names("rays+control", scenario)
    assert block(features, names, "control.") == [-1.0, -1.0, 1.0, -1.0]


def test_control_is_one_hot_over_the_scenarios_commands():
    scenario = load_scenario("complex")
    world = initial_world(scenario)
    names = feature_names("window+control", scenario)
    for command in valid_commands(world):
        features = phi(world, command, step(world, command), "window+control")
        expected = [1.0 if c == command else -1.0 for c in scenario.commands]
        assert block(features, names, "control.") == expected


# --------------------------------------------------------------------------------------------
# rays


def rays_of(scenario, robot, agents=()):
    world = World(scenario=scenario, tick=0, robot=robot, agents=tuple(agents))
    featurizer = Featurizer(scenario, "rays")
    return featurizer.phi(world, "stop", world)[:9].tolist()


def test_rays_see_agents_obstacles_and_the_closed_side_edges(scenario_from):
    scenario = corridor(scenario_from)
    agents = [Agent(0, (1, 4), "stop"), Agent(1, (0, 1), "right")]
    left, ahead, right = (rays_of(scenario, (1, 1), agents)[i:i + 3] for i in (0, 3, 6))
    assert left == [1.0, 1.0, 1.0]   # scripted agent next door, about to move: speed 1
    assert ahead == [3.0, 1.0, 0.25]  # ahead agent, period 4: speed 1/4 even while it waits
    assert right == [1.0, -1.0, 0.0]  # the static obstacle at (2, 1)


def test_rays_see_staying_agents_and_the_closed_side_edge(scenario_from):
    scenario = corridor(scenario_from)
    agents = [Agent(0, (1, 5), "up"), Agent(1, (0, 3), "stop")]
    rays = rays_of(scenario, (1, 3), agents)
    assert rays[0:3] == [1.0, 1.0, 0.0]   # a scripted agent that stays has speed 0
    assert rays[3:6] == [2.0, 1.0, 0.25]
    assert rays[6:9] == [2.0, -1.0, 0.0]  # the right map edge is closed: a static obstacle


def test_rays_through_an_open_edge_see_nothing_and_a_closed_one_is_an_obstacle(scenario_from):
    open_top = corridor(scenario_from, edges="top, bottom")
    closed = corridor(scenario_from, edges="")
    assert rays_of(open_top, (0, 1))[3:6] == [10.0, 0.0, 0.0]  # nothing in range: 10, 0, 0
    assert rays_of(closed, (0, 1))[3:6] == [5.0, -1.0, 0.0]    # the top edge, 5 cells up


# --------------------------------------------------------------------------------------------
# window


def window_of(scenario, robot, agents=()):
    world = World(scenario=scenario, tick=0, robot=robot, agents=tuple(agents))
    featurizer = Featurizer(scenario, "window")
    features = featurizer.phi(world, "stop", world)
    types, dx, dy = features[:25], features[25:50], features[50:75]
    grid = lambda a: np.asarray(a).reshape(5, 5)  # noqa: E731  rows top (dy=+2) to bottom
    return grid(types), grid(dx), grid(dy)


def test_window_holds_types_and_next_moves(open_room):
    agents = [Agent(0, (3, 4), "left"), Agent(1, (1, 2), "down"), Agent(2, (2, 1), "stop")]
    types, dx, dy = window_of(open_room, (2, 2), agents)
    assert types[0, 3] == 1 and (dx[0, 3], dy[0, 3]) == (-1, 0)   # (3, 4): dx +1, dy +2
    assert types[2, 1] == 1 and (dx[2, 1], dy[2, 1]) == (0, -1)   # (1, 2): left of the robot
    assert types[3, 2] == 1 and (dx[3, 2], dy[3, 2]) == (0, 0)    # (2, 1): below, staying
    assert (types == 1).sum() == 3
    assert (types == 0).sum() == 22
    assert not dx[types == 0].any() and not dy[types == 0].any()


def test_window_marks_obstacles_and_off_map_cells(scenario_from):
    scenario = scenario_from(
        """
        map: |
          ....
          .#..
          ....
        robot: [0, 0]
        waypoints: [[3, 2]]
        """
    )
    types, _, _ = window_of(scenario, (0, 0))
    # Rows dy = +2 .. -2, columns dx = -2 .. +2; the map occupies x >= 0, y in 0..2.
    expected = np.array([
        [-1, -1, 0, 0, 0],
        [-1, -1, 0, -1, 0],
        [-1, -1, 0, 0, 0],
        [-1, -1, -1, -1, -1],
        [-1, -1, -1, -1, -1],
    ])
    assert np.array_equal(types, expected)


def test_window_beyond_open_edges_is_clear(scenario_from):
    scenario = corridor(scenario_from, edges="top, bottom")
    types, _, _ = window_of(scenario, (0, 0))
    assert np.array_equal(types[4], [-1, -1, 0, 0, 0])  # two rows below: open, except left of x = 0
    assert np.array_equal(types[:, 0], [-1] * 5)         # left of the map: closed


# --------------------------------------------------------------------------------------------
# goal and done


def test_goal_signs_and_reached_bit(open_room):
    names = feature_names("window+control+goal", open_room)
    world = World(scenario=open_room, tick=0, robot=(3, 4))  # waypoint (4, 4)
    signs = {}
    for command in valid_commands(world):
        after = step(world, command)
        features = phi(world, command, after, "window+control+goal")
        signs[command] = (value(features, names, "goal.approach"), value(features, names, "goal.reached"))
    assert signs == {"left": (-1.0, 0.0), "stop": (0.0, 0.0), "right": (1.0, 1.0), "down": (-1.0, 0.0)}


def test_goal_geodesic_follows_walls(scenario_from):
    scenario = scenario_from(
        """
        map: |
          .....
          ####.
          .....
        robot: [1, 0]
        waypoints: [[1, 2]]
        """
    )
    world = initial_world(scenario)
    names = feature_names("window+control+goal-geodesic", scenario)
    manhattan = feature_names("window+control+goal", scenario)
    after = step(world, "right")
    geo = phi(world, "right", after, "window+control+goal-geodesic")
    plain = phi(world, "right", after, "window+control+goal")
    assert value(plain, manhattan, "goal.approach") == -1.0        # further as the crow flies
    assert value(geo, names, "goal-geodesic.approach") == 1.0      # closer around the wall


def test_done_bit_marks_padding_steps(open_room):
    names = feature_names("window+control+goal", open_room)
    world = World(scenario=open_room, tick=3, robot=(3, 4))
    finishing = step(world, "right")
    assert finishing.done
    first = phi(world, "right", finishing, "window+control+goal")
    padding = phi(finishing, "stop", step(finishing, "stop"), "window+control+goal")
    assert value(first, names, "done") == 0.0
    assert value(padding, names, "done") == 1.0
    assert value(padding, names, "goal.approach") == 0.0
    assert value(padding, names, "goal.reached") == 0.0


# --------------------------------------------------------------------------------------------
# Vectorised == reference


@pytest.mark.parametrize("scenario_name", ["simple-dynamic", "simple-static", "gateway-yield",
                                           "complex", "trap"])
def test_vectorised_features_equal_the_reference(scenario_name):
    scenario = load_scenario(scenario_name)
    rng = np.random.default_rng(3)
    for feature_set in FEATURE_SETS:
        featurizer = Featurizer(scenario, feature_set)
        world = initial_world(scenario)
        for _ in range(12):
            commands = valid_commands(world)
            layers, rows, expected = [], [], []
            for command in commands:
                after = step(world, command)
                layers.append(featurizer.layer(after.agents, world.agents))
                rows.append((world.robot, after.robot, COMMANDS.index(command),
                             world.waypoint_index, after.waypoint_index))
                expected.append(featurizer.phi(world, command, after))
            got = featurizer.edge_features(
                layers, np.arange(len(rows)),
                np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                np.array([r[2] for r in rows]), np.array([r[3] for r in rows]),
                np.array([r[4] for r in rows]),
                previous_command=np.full(len(rows), index_of(world.last_command)))
            assert got.dtype == featurizer.dtype
            assert np.array_equal(got.astype(np.float32), np.array(expected)), feature_set
            world = step(world, commands[rng.integers(len(commands))])


def test_turn_group_marks_changes_of_direction_and_starts_and_stops(open_room):
    """In an open room the robot at (1, 0) may go on, turn or stop, so every case is asserted."""
    featurizer = Featurizer(open_room, "window+control+goal-geodesic+turn")
    names = featurizer.names
    world = initial_world(open_room)

    def turn(before, command):
        out = featurizer.phi(before, command, step(before, command))
        return value(out, names, "turn.change"), value(out, names, "turn.startstop")

    assert turn(world, "stop") == (-1.0, -1.0)  # standing at the start, staying
    assert turn(world, "right") == (-1.0, 1.0)  # starting to move
    moving = step(world, "right")
    assert {"right", "up", "stop"} <= set(valid_commands(moving))
    assert turn(moving, "right") == (-1.0, -1.0)  # keeping the direction
    assert turn(moving, "up") == (1.0, -1.0)  # a change of moving direction
    assert turn(moving, "stop") == (-1.0, 1.0)  # stopping


@pytest.mark.parametrize("feature_set", sorted(FEATURE_SETS))
def test_done_steps_carry_one_constant_vector(feature_set):
    scenario = load_scenario("complex")
    featurizer = Featurizer(scenario, feature_set)
    world = initial_world(scenario)
    done = dataclasses.replace(world, waypoint_index=len(scenario.waypoints), last_command="left")
    later = step(step(done, "stop"), "stop")  # the agents have moved on
    expected = np.zeros(featurizer.dim, dtype=np.float32)
    expected[featurizer.names.index("done")] = 1.0
    for before in (done, later):
        assert np.array_equal(featurizer.phi(before, "stop", step(before, "stop")), expected)
    assert not np.array_equal(featurizer.phi(world, "stop", step(world, "stop")), expected)


# --------------------------------------------------------------------------------------------
# The registry of groups


def test_every_feature_set_names_registered_groups_and_every_group_is_used():
    used = {group for groups in FEATURE_SETS.values() for group in groups}
    assert used == set(FEATURE_GROUPS)
    assert set(FEATURE_GROUPS) == {"rays", "window", "control", "goal", "goal-geodesic", "done", "turn",
                                   "goal-route", "collision"}
    assert [name for name, cls in FEATURE_GROUPS.items() if cls.path] == ["turn"]


def test_a_registered_group_is_one_class():
    """A new group is one class: its names, reference and vectorised parts, registered."""
    class Column(FeatureGroup):
        name = "column-parity"

        @classmethod
        def names(cls, scenario):
            return ["column-parity"]

        def reference(self, before, command, after):
            return [float(after.robot[0] % 2)]

        def vectorised(self, steps):
            return (steps.robot_after[:, :1] % 2).astype(np.int8)

    register(Column)
    try:
        with pytest.raises(ValueError, match="registered twice"):
            register(Column)
        with pytest.raises(ValueError, match="without '\\+'"):  # it would split a set's name
            register(type("Plus", (Column,), {"name": "column+parity"}))
        scenario = load_scenario("complex")
        assert "column-parity+control" in FEATURE_SETS  # a set is named by its groups
        assert "column-parity" not in list(FEATURE_SETS)  # not documented
        featurizer = Featurizer(scenario, "column-parity+control")
        assert featurizer.names[:2] == ["column-parity", "control.up"] and featurizer.dim == 7
        world = initial_world(scenario)
        commands = valid_commands(world)
        afters = [step(world, c) for c in commands]
        got = featurizer.edge_features(
            [featurizer.layer(a.agents) for a in afters], np.arange(len(afters)),
            np.array([world.robot] * len(afters)), np.array([a.robot for a in afters]),
            np.array([COMMANDS.index(c) for c in commands]),
            np.zeros(len(afters), dtype=np.int64), np.array([a.waypoint_index for a in afters]))
        expected = [featurizer.phi(world, c, a) for c, a in zip(commands, afters)]
        assert np.array_equal(got.astype(np.float32), np.array(expected))
        assert {row[0] for row in expected} == {0.0, 1.0}
    finally:
        FEATURE_GROUPS.pop("column-parity")
    assert "column-parity+control" not in FEATURE_SETS


def test_agents_sharing_a_cell_are_seen_alike_by_both_paths(scenario_from):
    """Two agents on one cell: the vectorised layer shows the first, as ``World.agent_at``."""
    scenario = scenario_from(
        """
        map: |
          .....
          .....
          .....
        robot: [0, 1]
        waypoints: [[4, 1]]
        agents:
          - name: waits
            start: [2, 1]
            motion: {type: script, moves: S}
          - name: runs
            start: [3, 1]
            motion: {type: ahead, direction: left, period: 2}
        """
    )
    world = World(scenario=scenario, tick=0, robot=(0, 1),
                  agents=(Agent(0, (2, 1), "stop"), Agent(1, (2, 1), "left")))
    for feature_set in ("rays+control", "window+control"):
        featurizer = Featurizer(scenario, feature_set)
        layers = [featurizer.layer(world.agents)]
        expected = featurizer.phi(world, "stop", world)
        got = featurizer.edge_features(layers, np.zeros(1, dtype=np.intp), np.array([[0, 1]]),
                                       np.array([[0, 1]]), np.array([COMMANDS.index("stop")]),
                                       np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))
        assert np.array_equal(got[0].astype(np.float32), expected), feature_set
    rays = Featurizer(scenario, "rays").phi(world, "stop", world)
    assert rays[6:9].tolist() == [2.0, 1.0, 0.0]  # right: the first agent, staying, speed 0
