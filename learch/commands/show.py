"""``learch-nav show``: an ASCII picture of a scenario's world at its start (or a later tick).

Later ticks are reached with the robot standing still (``stop`` at every tick), which shows
how the agents move by themselves.
"""

from __future__ import annotations

import argparse

from learch.core.errors import UserError
from learch.render.ascii import LEGEND, world_to_ascii
from learch.core.scenario import load_scenario
from learch.core.world import initial_world, rollout


class ShowError(UserError):
    """A bad argument to ``learch-nav show``."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "show",
        help="draw a scenario's world as ASCII",
        description="Draw a scenario's start world (x from the left, y from the bottom).",
    )
    parser.add_argument(
        "--scenario", required=True, metavar="NAME_OR_PATH",
        help="a bundled scenario's name (see 'learch-nav scenarios') or a YAML file",
    )
    parser.add_argument(
        "--start", type=int, nargs=2, metavar=("X", "Y"),
        help="the robot's start cell (default: the scenario's first start)",
    )
    parser.add_argument(
        "--tick", type=int, default=0, metavar="T",
        help="draw the world after T ticks of the robot standing still (default 0)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    if not 0 <= args.tick <= scenario.horizon:
        raise ShowError(f"--tick: expected 0..{scenario.horizon} (the horizon), got {args.tick}")
    world = initial_world(scenario, None if args.start is None else tuple(args.start))
    world = rollout(world, ["stop"] * args.tick)[-1]
    print(world_to_ascii(world))
    print(LEGEND)
    return 0
