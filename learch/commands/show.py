"""``learch-nav show``: a picture of a scenario's world at its start (or a later tick): ASCII
on the terminal, or with ``--png FILE`` the app's rendering (:mod:`learch.render.image`).

Later ticks are reached with the robot standing still (``stop`` at every tick), which shows
how the agents move by themselves.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from learch.core.errors import UserError
from learch.core.fileio import write_atomic
from learch.core.scenario import load_scenario
from learch.core.world import World, initial_world, rollout
from learch.render.ascii import LEGEND, world_to_ascii
from learch.render.image import render_world, to_png


class ShowError(UserError):
    """A bad argument to ``learch-nav show``."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "show",
        help="draw a scenario's world as ASCII (or as a PNG image)",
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
        "--tick", "--ticks", dest="tick", type=int, default=0, metavar="T",
        help="draw the world after T ticks of the robot standing still (default 0)",
    )
    parser.add_argument(
        "--png", metavar="FILE", default=None,
        help="write the world as a PNG image (as the web app draws it) instead of ASCII",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    if not 0 <= args.tick <= scenario.horizon:
        raise ShowError(f"--tick: expected 0..{scenario.horizon} (the horizon), got {args.tick}")
    world = initial_world(scenario, None if args.start is None else tuple(args.start))
    world = rollout(world, ["stop"] * args.tick)[-1]
    if args.png is not None:
        path = write_png(world, args.png)
        print(f"learch-nav: wrote {path}")
        return 0
    print(world_to_ascii(world))
    print(LEGEND)
    return 0


def write_png(world: World, filename: str) -> Path:
    """Render ``world`` and write it atomically as a PNG file; a bad path is a ShowError."""
    path = Path(filename).expanduser()
    if path.suffix.lower() != ".png":
        raise ShowError(f"--png: {filename}: expected a file name ending in .png")
    if path.is_dir():
        raise ShowError(f"--png: {filename}: is a folder")
    folder = next((p for p in path.parents if p.exists()), None)
    if folder is not None and not folder.is_dir():
        raise ShowError(f"--png: {filename}: {folder} is not a folder")
    data = to_png(render_world(world))
    try:
        return write_atomic(path, data)
    except OSError as error:
        raise ShowError(f"--png: {filename}: cannot write ({error.strerror or error})") from None
