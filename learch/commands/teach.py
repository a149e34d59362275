"""``learch-nav teach``: a scripted teacher in the loop, headless (docs/design.md §8; :mod:`learch.teach`).

Every protocol starts from the same seed demonstrations; then whole demonstrations
(``demos``), take-overs where the teacher sees trouble (``corrections``: the first avoidable
collision or stall it sees, stepped back to the tick where it began) or take-overs where the
robot asks for help (``asked``), until the budget of teacher ticks is spent. After every round
the model is tested on held-out tests: by default, for a bundled world with bundled held-out
variants (``complex``: ``complex-heldout-*``) those, else the world's held-out starts and a
held-out waypoint variant. Writes ``DIR/teach.csv``, ``DIR/teach.png`` and
``DIR/corrections.csv`` (one row per correction: fixed, regressed, retrain time).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from pathlib import Path

from learch.core.errors import UserError

HELDOUT_STARTS = 4


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "teach", help="a scripted teacher in the loop: learning curves against teacher effort",
        description="Teach a learner with the scripted demonstrator standing in for a person: "
        "whole demonstrations, corrections after trouble, or take-overs where the robot asks; "
        "held-out success and collisions after every round against the teacher's commands.")
    parser.add_argument("--scenario", nargs="+", required=True, metavar="S",
                        help="training scenarios: bundled names or scenario files")
    parser.add_argument("--teacher", default="demonstrator:smooth:0.1",
                        help="demonstrator[:STYLE[:NOISE]] (default demonstrator:smooth:0.1)")
    parser.add_argument("--protocol", nargs="+", default=["demos", "corrections"],
                        choices=("demos", "corrections", "asked"),
                        help="protocols (default: demos corrections)")
    parser.add_argument("--budget", type=int, required=True, metavar="TICKS",
                        help="teacher ticks per session, the seed demonstrations' included")
    parser.add_argument("--test", nargs="+", default=None, metavar="T",
                        help="held-out scenarios, tested from their starts (default: see above)")
    parser.add_argument("--learner", nargs="+", default=["paper"], choices=("paper", "safe"))
    parser.add_argument("--seeds", type=int, default=3, metavar="K", help="seeds 0..K-1")
    parser.add_argument("--seed-demos", type=int, default=2, metavar="K",
                        help="whole demonstrations per scenario every protocol starts from")
    parser.add_argument("--steps", type=int, default=5, metavar="N", help="the learner's N")
    parser.add_argument("--takeover-ticks", type=int, default=12, metavar="T",
                        help="teacher commands per take-over (default 12)")
    parser.add_argument("--stall-ticks", type=int, default=6, metavar="K",
                        help="ticks without progress the teacher reads as a stall (default 6)")
    parser.add_argument("--max-ticks", type=int, default=None, metavar="T",
                        help="episode length limit (default: the scenario's horizon)")
    parser.add_argument("--max-rounds", type=int, default=None, metavar="R",
                        help="stop a session after R rounds")
    parser.add_argument("--no-rollback", action="store_true",
                        help="keep every correction (default: as the page, roll back a "
                        "correction that does worse on the training starts)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=int, default=None, metavar="K", help="local processes")
    where.add_argument("--cluster", default=None, metavar="ADDR",
                       help="a Dask scheduler address or local:K")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR")
    parser.set_defaults(func=run)


def _positive(name: str, value: int | None, low: int = 1) -> None:
    if value is not None and value < low:
        raise UserError(f"{name}: must be at least {low}, got {value}")


def default_tests(scenario, text: str) -> list[tuple[str, dict, list]]:
    """Held-out tests of one training scenario (module docstring)."""
    from learch.core.scenario import bundled_names, load_scenario
    from learch.repro.beyond import HELDOUT_STARTS_SEED, VARIANT_SEED
    from learch.repro.beyond_worlds import (FamilyWorld, validation_starts,
                                            waypoint_variant_text)
    from learch.teach.run import scenario_data

    named = [n for n in bundled_names() if n.startswith(f"{scenario.name}-heldout")]
    if named:
        loaded = [load_scenario(n) for n in named]
        return [(n, scenario_data(s), list(s.starts)) for n, s in zip(named, loaded)]
    starts = validation_starts(scenario, HELDOUT_STARTS, HELDOUT_STARTS_SEED)
    variant = waypoint_variant_text(FamilyWorld("", scenario, text), VARIANT_SEED)
    data = {"text": variant, "source": f"{scenario.name}-waypoints",
            "name": f"{scenario.name}-waypoints"}
    return [(f"{scenario.name} held-out starts", scenario_data(scenario, text), starts),
            (f"{scenario.name} held-out waypoints", data, list(scenario.starts))]


def build_job(args: argparse.Namespace) -> dict:
    from learch.core.scenario import load_scenario, resolve
    from learch.teach.corrections import CorrectionSettings
    from learch.teach.loop import TeachSettings
    from learch.teach.run import job_data, scenario_data
    from learch.teach.teacher import TeacherSpec

    for name in ("--budget", "--seeds", "--steps", "--takeover-ticks", "--stall-ticks",
                 "--max-ticks", "--max-rounds", "--jobs"):
        _positive(name, getattr(args, name[2:].replace("-", "_")))
    _positive("--seed-demos", args.seed_demos, 1)
    if args.steps > 5:
        raise UserError(f"--steps: must be in 1..5, got {args.steps}")
    teacher = TeacherSpec.parse(args.teacher)
    scenarios, tests = [], []
    for name in args.scenario:
        scenario = load_scenario(name)
        text = resolve(name).read_text(encoding="utf-8")
        scenarios.append(scenario_data(scenario, text))
        if args.test is None:
            tests += default_tests(scenario, text)
    for name in args.test or ():
        scenario = load_scenario(name)
        tests.append((name, scenario_data(scenario, resolve(name).read_text(encoding="utf-8")),
                      list(scenario.starts)))
    settings = TeachSettings(budget=args.budget, seed_demos=args.seed_demos, steps=args.steps,
                             takeover_ticks=args.takeover_ticks, stall_ticks=args.stall_ticks,
                             max_ticks=args.max_ticks, max_rounds=args.max_rounds,
                             corrections=CorrectionSettings(rollback=not args.no_rollback))
    return job_data(scenarios, tests, teacher, settings)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from learch.commands.common import output_folder
    from learch.teach.loop import rates
    from learch.teach.report import plot, write_csv
    from learch.teach.run import run_teach

    job = build_job(args)
    out = output_folder(str(args.out))
    keys = [(p, learner, seed) for p in args.protocol for learner in args.learner
            for seed in range(args.seeds)]
    with tqdm(total=len(keys), desc="teach", unit="session", file=sys.stderr,
              disable=args.quiet, dynamic_ncols=True) as bar:
        results = run_teach(job, keys, jobs=args.jobs, cluster=args.cluster,
                            done=lambda key: bar.update(1))
    rows = [row for r in results.values() for row in r["rows"]]
    corrections = [{"protocol": k[0], "learner": k[1], "seed": k[2], **c}
                   for k, r in results.items() for c in r["corrections"]]
    write_csv(rows, out / "teach.csv")
    write_corrections(corrections, out / "corrections.csv")
    plot(rows, out / "teach.png", title=f"{', '.join(args.scenario)}; teacher {args.teacher}")
    for protocol in args.protocol:
        for learner in args.learner:
            last = [r["rows"][-1] for k, r in results.items() if k[:2] == (protocol, learner)]
            mine = [c for c in corrections if (c["protocol"], c["learner"]) == (protocol, learner)]
            rate = rates(mine)
            line = (f"{protocol:<12} {learner:<6} ticks {_mean(last, 'teacher_ticks'):6.0f}  "
                    f"held-out success {_mean(last, 'success_rate'):.2f}  collisions "
                    f"{_mean(last, 'collisions'):.2f}")
            if mine:
                line += (f"  corrections {rate['corrections']}, fixed {rate['fix_rate']:.2f}, "
                         f"regressed {rate['regression_rate']:.2f}")
            print(line)
    print(f"wrote {out / 'teach.csv'}, {out / 'teach.png'}, {out / 'corrections.csv'}")
    return 0


def _mean(rows, key) -> float:
    values = [float(r[key]) for r in rows]
    return sum(values) / len(values) if values else math.nan


def write_corrections(corrections, path: Path) -> None:
    from learch.core.fileio import write_atomic

    buffer = io.StringIO()
    if corrections:
        writer = csv.DictWriter(buffer, fieldnames=list(corrections[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(corrections)
    write_atomic(path, buffer.getvalue())
