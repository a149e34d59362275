"""``learch-nav replay``: two policies drive one scenario from one start, side by side, written
as an animated GIF or an MP4 video (docs/design.md §6, Compare; :mod:`learch.render.movie`).

Each side is a model file (LEARCH or behaviour cloning, told apart by content as in
``learch-nav eval``) or a named policy (:class:`learch.policies.PolicySpec`):
``demonstrator`` (or ``demonstrator:<style>``), ``baseline`` (the behaviour-cloning baseline
fitted on ``--demos``), or a learned one trained on ``--demos`` (``learch:3,shield``). Both sides start from the same world and
step together until both have ended (last waypoint, horizon or ``--max-ticks``). Frame ``k``
shows both at tick ``k``: one frame per tick played, after the start's. A LEARCH side shows
the N-step plan it chose at each tick (``--no-plan`` hides it).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from learch.commands.common import load_demos, load_policy_model, parse_start, policy_spec
from learch.core.errors import UserError

DEFAULT_FPS = 8.0


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "replay",
        help="write two policies driving side by side as a GIF or MP4",
        description="Replay two policies side by side from one start and write the frames "
        "(one per tick) as an animated GIF or an MP4 video.",
    )
    for side in ("left", "right"):
        parser.add_argument(f"--{side}", required=True, metavar="MODEL",
                            help="a model file, 'demonstrator[:style]', 'baseline' or another "
                            "named policy such as 'learch:3,shield' (trained on --demos)")
    parser.add_argument("--scenario", required=True, metavar="NAME_OR_PATH",
                        help="a bundled scenario's name or a YAML file")
    parser.add_argument("--start", default=None, metavar="X,Y",
                        help="the robot's start cell (default: the scenario's first start)")
    parser.add_argument("--out", required=True, type=Path, metavar="FILE",
                        help="the movie to write: FILE.gif or FILE.mp4")
    parser.add_argument("--fps", type=float, default=DEFAULT_FPS,
                        help=f"frames (ticks) per second (default {DEFAULT_FPS:g})")
    parser.add_argument("--max-ticks", type=int, default=None, metavar="T",
                        help="stop after T ticks (default: the scenario's horizon)")
    parser.add_argument("--demos", type=Path, default=None, metavar="DIR",
                        help="demonstrations to fit the 'baseline' side on")
    parser.add_argument("--no-plan", action="store_true",
                        help="do not draw the LEARCH plans")
    parser.set_defaults(func=run)


def side_policy(text: str, option: str, scenario, demos_dir: Path | None):
    """The policy of one side and its label: a model file, or a named policy
    (:mod:`learch.policies`; ``baseline`` is fitted on this scenario's ``--demos``)."""
    from learch.policies import MissingModel, PolicyKind, build

    if text.split(":", 1)[0].split(",", 1)[0] not in {kind.value for kind in PolicyKind}:
        spec, model = load_policy_model(Path(text))
        label = f"LEARCH N={spec.n}" if spec.kind is PolicyKind.LEARCH else Path(text).stem
        return build(spec, models={spec.n or 1: model}), label
    spec = policy_spec(text, option)
    demos = None
    if spec.kind is not PolicyKind.DEMONSTRATOR:
        if demos_dir is None:
            raise UserError(f"{option} {text}: give --demos DIR to fit the {spec.kind.value} on")
        demos = [d for d in load_demos(demos_dir)
                 if d.scenario.content_hash == scenario.content_hash]
        if not demos:
            raise UserError(f"{demos_dir}: --demos: no demonstration of scenario "
                            f"{scenario.name!r} to fit the {spec.kind.value} on")
    try:
        policy = build(spec, demos=demos)
    except MissingModel as error:
        raise UserError(f"{option}: {error}") from None
    return policy, text


def drive(policy, world, limit: int, with_plan: bool):
    """The worlds of ``policy`` driving from ``world`` and, for a planner, its plan at each."""
    from learch.core.world import step, valid_commands
    from learch.policies import Planner
    from learch.render.overlays import plan_overlay

    with_plan = with_plan and isinstance(policy, Planner)
    worlds, plans = [world], []
    while not world.over and world.tick < limit:
        if with_plan:
            plan = policy.plan(world)
            plans.append(plan_overlay(world, plan.commands, plan.first_command_costs))
        command = policy.act(world)
        if command not in valid_commands(world):
            raise UserError(f"the policy returned {command!r} at tick {world.tick}, which is "
                            f"not valid there")
        world = step(world, command)
        worlds.append(world)
    return tuple(worlds), tuple(plans)


def run(args: argparse.Namespace) -> int:
    from learch.core.fileio import write_atomic
    from learch.core.scenario import load_scenario
    from learch.core.world import initial_world
    from learch.render.movie import FORMATS, Track, encode_movie, replay_frames

    suffix = args.out.suffix.lower()
    if suffix not in FORMATS:
        raise UserError(f"--out: {args.out}: expected a file name ending in "
                        f"{' or '.join(FORMATS)}")
    if args.fps <= 0:
        raise UserError(f"--fps: must be positive, got {args.fps:g}")
    if args.max_ticks is not None and args.max_ticks < 1:
        raise UserError(f"--max-ticks: must be at least 1, got {args.max_ticks}")
    scenario = load_scenario(args.scenario)
    start = None
    if args.start is not None:
        start = parse_start(args.start)
        if not scenario.is_free(start):
            raise UserError(f"--start: cell {list(start)} is not a free cell of scenario "
                            f"{scenario.name!r}")
    world = initial_world(scenario, start)
    limit = scenario.horizon if args.max_ticks is None else args.max_ticks
    tracks = []
    for option, spec in (("--left", args.left), ("--right", args.right)):
        policy, label = side_policy(spec, option, scenario, args.demos)
        worlds, plans = drive(policy, world, limit, not args.no_plan)
        tracks.append(Track(label, worlds, plans))
    frames = replay_frames(tracks, show_plan=not args.no_plan)
    data = encode_movie(frames, suffix, fps=args.fps)
    try:
        path = write_atomic(args.out.expanduser(), data)
    except OSError as error:
        raise UserError(f"--out: {args.out}: cannot write ({error.strerror or error})") from None
    ticks = len(frames) - 1
    print(f"learch-nav: wrote {path} ({len(frames)} frames: tick 0 to {ticks})")
    return 0
