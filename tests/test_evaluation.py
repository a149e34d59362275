"""Evaluation metrics on hand-made worlds and policies whose answers are known (docs/design.md §5)."""

from __future__ import annotations

import math

import pytest
from small_worlds import DEAD_END

from learch.core import grid

from learch.demos.files import Demonstration
from learch.evaluation.episodes import (
    Episode,
    PolicyError,
    count_direction_changes,
    episode_starts,
    evaluate,
    first_command_agreement,
    longest_stall,
    rollout_policy,
)
from learch.core.scenario import parse_scenario
from learch.core.world import valid_commands

OPEN_ROOM = """
name: room
map: |
  ......
  ......
  ......
  ......
  ......
  ......
starts: [[0, 0], [5, 0]]
waypoints: [[5, 5]]
horizon: 30
"""

# An agent walks down column 2 and back up again, forever; the robot's path along row 1 meets it.
CROSSING = """
name: crossing
map: |
  .....
  .....
  .....
robot: [0, 1]
waypoints: [[4, 1]]
horizon: 20
agents:
  - name: walker
    start: [2, 2]
    motion: {type: script, moves: "DSUS", loop: true}
"""

WALL = """
name: wall
map: |
  .....
  .###.
  .....
robot: [2, 0]
waypoints: [[2, 2]]
horizon: 40
"""


class Script:
    """A policy replaying a command list, then stopping."""

    def __init__(self, commands):
        self.commands = list(commands)

    def act(self, world):
        if world.tick < len(self.commands):
            return self.commands[world.tick]
        return "stop"


class AlwaysStop:
    def act(self, world):
        return "stop"


class Greedy:
    """Up while possible, then right: reaches [5, 5] from any start of the open room."""

    def act(self, world):
        valid = valid_commands(world)
        target = world.active_waypoint
        if target[1] > world.robot[1] and "up" in valid:
            return "up"
        if target[0] > world.robot[0]:
            return "right"
        return "left"


@pytest.fixture
def room():
    return parse_scenario(OPEN_ROOM)


def test_always_stop_is_stuck_and_fails(room):
    episode = rollout_policy(AlwaysStop(), room, stuck_ticks=10)
    assert not episode.success
    assert episode.stuck
    assert episode.ticks == room.horizon
    assert episode.longest_stall == room.horizon
    assert episode.stops == room.horizon
    assert episode.direction_changes == 0
    assert episode.waypoints_reached == 0


def test_straight_path_succeeds_without_turns_beyond_the_corner(room):
    episode = rollout_policy(Greedy(), room)
    assert episode.success
    assert episode.ticks == 10
    assert episode.commands == ("up",) * 5 + ("right",) * 5
    assert episode.direction_changes == 1
    assert not episode.stuck
    assert episode.collisions == 0
    assert episode.waypoints_reached == 1


def test_zig_zag_direction_changes_counted_by_hand(room):
    # up right up right ... : 9 changes over 10 moves; the stop in the middle changes nothing.
    commands = ["up", "right", "up", "right", "stop", "up", "right", "up", "right", "up", "right"]
    episode = rollout_policy(Script(commands), room)
    assert episode.success
    assert episode.commands == tuple(commands)
    assert episode.direction_changes == 9
    assert episode.stops == 1


@pytest.mark.parametrize(
    ("commands", "changes"),
    [
        ([], 0),
        (["stop", "stop"], 0),
        (["up", "up", "up"], 0),
        (["up", "stop", "up"], 0),
        (["up", "stop", "right"], 1),
        (["up", "down", "up"], 2),
        (["left", "left", "up", "stop", "stop", "up", "right"], 2),
    ],
)
def test_count_direction_changes(commands, changes):
    assert count_direction_changes(commands) == changes


def test_stall_shorter_than_k_is_not_stuck(room):
    # Five stops, then the straight path: a stall of 5 ticks.
    commands = ["stop"] * 5 + ["up"] * 5 + ["right"] * 5
    assert rollout_policy(Script(commands), room, stuck_ticks=6).stuck is False
    episode = rollout_policy(Script(commands), room, stuck_ticks=5)
    assert episode.stuck and episode.success and episode.longest_stall == 5


def test_moving_away_and_back_is_no_progress(room):
    # From [0, 0]: up, down, up, down ... never closer than after the first up.
    episode = rollout_policy(Script(["up", "down"] * 15), room, stuck_ticks=10)
    assert not episode.success
    assert episode.stuck
    assert episode.longest_stall == 29
    assert episode.direction_changes == 29


def test_detour_around_a_wall_is_progress():
    wall = parse_scenario(WALL)
    assert grid.geodesic_distances(wall, (2, 2))[0, 2] == 6  # around the wall, not 2
    # Left, left, up, up, right, right: Manhattan distance grows first, geodesic falls.
    episode = rollout_policy(Script(["left", "left", "up", "up", "right", "right"]), wall,
                             stuck_ticks=1)
    assert episode.success
    assert not episode.stuck
    assert episode.longest_stall == 0


def test_a_detour_through_fresh_cells_is_not_stuck(room):
    # From [5, 0] the long way round: ten ticks that bring the robot no closer than at the start.
    commands = ["left"] * 5 + ["up"] * 5 + ["right"] * 5
    episode = rollout_policy(Script(commands), room, start=(5, 0), stuck_ticks=3)
    assert episode.success
    assert not episode.stuck
    assert episode.longest_stall == 0


def test_pacing_over_visited_cells_is_a_stall(room):
    # Out three cells and back, twice: the second pass and the way back visit no new cell.
    commands = ["right"] * 3 + ["left"] * 3 + ["right"] * 3 + ["left"] * 3
    episode = rollout_policy(Script(commands), room, max_ticks=12)
    assert episode.longest_stall == 9
    assert longest_stall(episode.worlds()) == 9
    # A new waypoint forgets the cells visited on the way to the previous one.
    two = parse_scenario(OPEN_ROOM.replace("waypoints: [[5, 5]]", "waypoints: [[2, 0], [5, 5]]"))
    back = rollout_policy(Script(["right", "right", "left"]), two, max_ticks=3)
    assert back.waypoints_reached == 1
    assert back.longest_stall == 0
    assert rollout_policy(Script(["right", "right", "left"]), room, max_ticks=3).longest_stall == 1


def test_collisions_counted_through_the_rollout():
    crossing = parse_scenario(CROSSING)
    # The walker is at [2, 1] at ticks 1-2 and at [2, 2] at ticks 3-4, and so on.
    straight = rollout_policy(Script(["right"] * 4), crossing)
    assert straight.success
    assert straight.collisions == 1  # robot enters [2, 1] at tick 2 while the walker is there
    waiting = rollout_policy(Script(["right", "stop", "stop", "right", "right", "right"]), crossing)
    assert waiting.success
    assert waiting.collisions == 0
    # Standing in the walker's way: it steps onto the robot every four ticks.
    blocked = rollout_policy(Script(["right", "right"] + ["stop"] * 18), crossing)
    assert blocked.collisions > 1
    assert blocked.collisions == blocked.worlds()[-1].collisions


def test_episode_replays_exactly(room):
    episode = rollout_policy(Greedy(), room, start=(5, 0))
    worlds = episode.worlds()
    assert len(worlds) == len(episode.commands) + 1
    assert worlds[0].robot == (5, 0)
    assert worlds[-1].done
    assert worlds[-1].tick == episode.ticks


def test_max_ticks_cuts_the_episode(room):
    episode = rollout_policy(Greedy(), room, max_ticks=4)
    assert episode.ticks == 4 and not episode.success and len(episode.commands) == 4


def test_invalid_command_is_a_policy_error(room):
    with pytest.raises(PolicyError, match=r"returned 'left' at tick 0 .*valid: up, stop, right"):
        rollout_policy(Script(["left"]), room)
    with pytest.raises(PolicyError, match="'jump'"):
        rollout_policy(Script(["jump"]), room)


def test_evaluate_aggregates_means_and_rates(room):
    summary = evaluate(Greedy(), room)
    assert summary.n_episodes == 2
    assert [e.start for e in summary.episodes] == [(0, 0), (5, 0)]
    # From [0, 0]: 10 ticks, 1 turn. From [5, 0]: 5 ups, 0 turns.
    assert summary.success_rate == 1.0
    assert summary.ticks == pytest.approx((10 + 5) / 2)
    assert summary.direction_changes == pytest.approx(0.5)
    assert summary.stuck_rate == 0.0
    assert summary.waypoints == 1.0
    stop = evaluate(AlwaysStop(), room, episodes=3)
    assert stop.success_rate == 0.0 and stop.stuck_rate == 1.0 and stop.n_episodes == 3
    data = summary.to_dict()
    for key in ("scenario", "episodes", "success_rate", "collisions", "direction_changes",
                "stuck_rate", "ticks", "waypoints"):
        assert key in data


def test_mixed_summary_rates(room):
    class StopOnTheRight:
        def act(self, world):
            return "stop" if world.robot[0] == 5 and world.robot[1] == 0 else Greedy().act(world)

    summary = evaluate(StopOnTheRight(), room)
    assert summary.success_rate == 0.5
    assert summary.stuck_rate == 0.5
    assert summary.ticks == pytest.approx((10 + room.horizon) / 2)


def test_episode_starts_cycle_and_explicit(room):
    assert episode_starts(room, episodes=5) == [(0, 0), (5, 0), (0, 0), (5, 0), (0, 0)]
    assert episode_starts(room, episodes=2, seed=1) == [(5, 0), (0, 0)]
    assert episode_starts(room, starts=[(3, 3)], episodes=2) == [(3, 3), (3, 3)]
    summary = evaluate(Greedy(), room, starts=[(2, 4)])
    assert summary.episodes[0].start == (2, 4)
    assert summary.ticks == 4
    with pytest.raises(ValueError):
        episode_starts(room, episodes=0)


def test_first_command_agreement(room):
    demo = Demonstration(scenario=room, start=(0, 0), commands=("up",) * 5 + ("right",) * 5)
    agreement = first_command_agreement(Greedy(), [demo])
    assert (agreement.agreed, agreement.total) == (10, 10)
    assert agreement.rate == 1.0
    other = Demonstration(scenario=room, start=(0, 0), commands=("right",) * 5 + ("up",) * 5)
    agreement = first_command_agreement(Greedy(), [demo, other])
    # On `other` Greedy says up everywhere: wrong on the first five worlds, right on the rest.
    assert agreement.total == 20
    assert agreement.agreed == 15
    assert agreement.mismatches == 5
    assert math.isnan(first_command_agreement(Greedy(), []).rate)


def test_first_command_agreement_counts_only_the_demonstrated_stretch(room):
    correction = Demonstration(scenario=room, start=(0, 0),
                               commands=("right",) * 5 + ("up",) * 5, instances_from=5)
    agreement = first_command_agreement(Greedy(), [correction])
    assert (agreement.agreed, agreement.total) == (5, 5)


def test_episode_to_dict_is_json_ready(room):
    import json

    episode = rollout_policy(Greedy(), room)
    assert isinstance(episode, Episode)
    data = json.loads(json.dumps(episode.to_dict()))
    assert data["success"] is True and data["commands"][0] == "up"


def test_summary_prints_its_figures_on_one_line():
    from learch.core.scenario import load_scenario
    from learch.evaluation.episodes import evaluate

    class Stop:
        def act(self, world):
            return "stop"

    text = repr(evaluate(Stop(), load_scenario("simple-static"), episodes=2))
    assert "\n" not in text and "commands" not in text
    assert text.startswith("Summary(simple-static: 2 episodes, success 0.00,")


# --------------------------------------------------------------------------------------------
# Avoidable collisions (docs/design.md §7): the excess over the fewest new collisions of any valid command


# The robot in the corner of an L; agent A steps onto its cell, agent B onto A's old cell.
CORNER = """
name: corner
map: |
  .#
  ..
robot: [1, 0]
waypoints: [[0, 1]]
horizon: 6
agents:
  - name: a
    start: [0, 0]
    motion: {type: script, moves: "R"}
  - name: b
    start: [0, 1]
    motion: {type: script, moves: "D"}
"""


def test_a_collision_another_command_avoided_is_avoidable():
    crossing = parse_scenario(CROSSING)
    # At tick 1 the walker stands on [2, 1]; `right` walks into it, `stop` would not have.
    straight = rollout_policy(Script(["right"] * 4), crossing)
    assert (straight.collisions, straight.avoidable_collisions) == (1, 1)
    waiting = rollout_policy(Script(["right", "stop", "stop", "right", "right", "right"]), crossing)
    assert (waiting.collisions, waiting.avoidable_collisions) == (0, 0)
    # Standing in the walker's way every time it comes down: stepping aside was always possible.
    blocked = rollout_policy(Script(["right", "right"] + ["stop"] * 18), crossing)
    assert blocked.avoidable_collisions == blocked.collisions > 1


def test_a_robot_cornered_in_a_dead_end_collides_unavoidably():
    dead_end = parse_scenario(DEAD_END)
    # Tick 0: `stop` is safe (`right` would meet the intruder on [1, 0]). Tick 1: the intruder
    # steps onto [0, 0]: staying is a collision and `right` a swap, so nothing escapes it.
    episode = rollout_policy(Script(["stop", "stop"] + ["right"] * 4), dead_end)
    assert episode.success
    assert (episode.collisions, episode.avoidable_collisions) == (1, 0)
    # Walking out to meet it on [1, 0] at tick 0 was avoidable (`stop` was safe then).
    eager = rollout_policy(Script(["right", "stop", "right", "right", "right"]), dead_end)
    assert eager.success
    assert eager.worlds()[1].collided == (0,)
    assert (eager.collisions, eager.avoidable_collisions) == (1, 1)


def test_the_excess_over_the_fewest_possible_collisions_counts():
    corner = parse_scenario(CORNER)
    # Tick 0: `stop` meets a (1 collision), `left` swaps with a and lands on b's new cell (2).
    left = rollout_policy(Script(["left", "up"]), corner)
    assert left.success
    assert (left.collisions, left.avoidable_collisions) == (2, 1)
    # Stopping: a steps onto the robot, then stays; `left` would be b's cell: every tick collides.
    stay = rollout_policy(AlwaysStop(), corner)
    assert stay.collisions == corner.horizon
    assert stay.avoidable_collisions == 0


def test_avoidable_collisions_recount_from_the_worlds():
    from learch.evaluation.episodes import avoidable_at, avoidable_collisions

    crossing = parse_scenario(CROSSING)
    episode = rollout_policy(Script(["right", "right", "stop", "left", "right", "stop", "right"]),
                             crossing)
    worlds = episode.worlds()
    assert avoidable_collisions(worlds) == episode.avoidable_collisions
    per_tick = [avoidable_at(b, a) for b, a in zip(worlds, worlds[1:])]
    new = [a.collisions - b.collisions for b, a in zip(worlds, worlds[1:])]
    assert all(0 <= k <= n for k, n in zip(per_tick, new))
    assert avoidable_collisions(worlds[:1]) == 0


def test_summary_reports_mean_avoidable_collisions():
    crossing = parse_scenario(CROSSING)
    summary = evaluate(Script(["right"] * 4), crossing, episodes=2)
    assert summary.avoidable_collisions == 1.0
    data = summary.to_dict()
    assert data["avoidable_collisions"] == 1.0 and data["collisions"] == 1.0
    assert "(1.00 avoidable)" in repr(summary)
    assert rollout_policy(Script(["right"] * 4), crossing).to_dict()["avoidable_collisions"] == 1


def test_one_metric_list_feeds_the_summary_its_dict_and_every_table(room):
    """The figures are declared once, in :class:`Summary` (METRICS): each is the mean of its
    Episode field; ``to_dict``, ``eval``'s table, the sweep's and the beyond tables' columns
    are that list, so a figure added there reaches all of them."""
    import dataclasses

    from learch.commands import eval as eval_command
    from learch.evaluation.episodes import METRICS, REPORTED, Summary
    from learch.repro import beyond
    from learch.sweep import cell

    summary = Summary(room, (rollout_policy(Greedy(), room, start=(0, 0)),
                             rollout_policy(AlwaysStop(), room, start=(5, 0))))
    fields = {f.name for f in dataclasses.fields(Episode)}
    figures = fields - {"scenario", "start", "commands", "longest_stall"}
    assert {metric.field for metric in METRICS} == figures  # every figure has one metric
    for metric in METRICS:
        values = [float(getattr(e, metric.field)) for e in summary.episodes]
        assert getattr(summary, metric.name) == pytest.approx(sum(values) / len(values))
    assert summary.success_rate == 0.5 and summary.stuck_rate == 0.5
    assert list(summary.to_dict()) == ["scenario", "episodes"] + [m.name for m in METRICS]
    assert cell.METRICS == tuple(m.name for m in REPORTED)
    assert beyond.METRICS == tuple((m.name, m.field) for m in REPORTED)
    assert [key for _, key in beyond._COLUMNS][:-1] == [m.name for m in REPORTED]
    assert math.isnan(Summary(room, ()).ticks)

    import contextlib
    import io

    row = {"model": "m", "n_steps": 1, "scenario": "room", "episodes": 2, **summary.to_dict()}
    with contextlib.redirect_stdout(io.StringIO()) as out:
        eval_command.print_table([row])
    assert out.getvalue().splitlines()[0].split()[4:] == [m.title for m in METRICS]
