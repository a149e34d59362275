"""``learch-nav train``: LEARCH models for several horizons N from a folder of demonstrations.

One model per N (docs/design.md §3, paper Algorithm 1), each written as ``learch-N<N>.json`` in the
output folder; with ``--baseline`` also the behaviour-cloning baseline as ``baseline.json``.
Skipped demonstration files are reported as warnings on stderr; a progress bar per N shows
the iterations (on a terminal); the final three errors of the paper are printed per N.

The folder's files may be listed in any order: the learner sorts the demonstrations by content
(:mod:`learch.learn.ordering`), so the same set of demonstrations gives identical model files,
whatever the files are called. ``--cost`` picks the step-indexed (the paper's) or the
step-shared cost, ``--safety`` how the models act on predicted collisions (stored in the model
file as its acting default), ``--train-safety`` whether training keeps to collision-free
candidates (docs/design.md §7).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learch.core.errors import UserError
from learch.commands.common import load_demos
from learch.core.fileio import writable_folder

MAX_STEPS = 5


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train LEARCH models (one per horizon N) from demonstrations",
        description="Train one LEARCH model per horizon N from a folder of demonstration files "
        "and write them as learch-N<N>.json.",
    )
    parser.add_argument("--demos", required=True, type=Path, metavar="DIR",
                        help="folder of demonstration files")
    parser.add_argument("--steps", type=int, nargs="+", default=[1, 5], metavar="N",
                        help=f"horizons to train, each 1..{MAX_STEPS} (default: 1 5)")
    parser.add_argument("--feature-set", default=None, metavar="F",
                        help="feature set name, one of: " + ", ".join(_feature_sets())
                        + " (default: the scenario's default)")
    parser.add_argument("--cost", choices=("indexed", "shared"), default="indexed",
                        help="step-indexed cost (the paper's) or one per-step cost shared by the "
                        "N steps (default indexed)")
    parser.add_argument("--safety", choices=("shield", "off"), default="off",
                        help="acting default stored in the models: shield (never choose a "
                        "predicted collision when a collision-free plan exists) or off (the "
                        "paper's plain argmin); default off")
    parser.add_argument("--train-safety", choices=("off", "filter"), default="off",
                        help="filter: the training searches keep to collision-free candidates "
                        "(default off)")
    parser.add_argument("--n-iter", type=int, default=None, metavar="T",
                        help="LEARCH iterations (default: the learner's)")
    parser.add_argument("--refine", choices=("auto", "never", "always"), default="auto",
                        help="data-set refinement (paper Algorithm 1, line 9; default auto)")
    parser.add_argument("--seed", type=int, default=0, help="random state (default 0)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="folder for the model files (created if missing)")
    parser.add_argument("--baseline", action="store_true",
                        help="also train the behaviour-cloning baseline (baseline.json)")
    parser.set_defaults(func=run)


def _feature_sets() -> list[str]:
    from learch.learn.features import FEATURE_SETS

    return list(FEATURE_SETS)


def check_feature_set(name: str | None, option: str = "--feature-set") -> None:
    if name is None:
        return
    from learch.learn.features import feature_groups

    try:
        feature_groups(name)
    except ValueError as error:  # says what is wrong with the name, and lists the groups
        raise UserError(f"{option}: {error}") from None


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from learch.learn.learner import Learch, NoTrainingInstances

    steps = list(dict.fromkeys(args.steps))
    for n in steps:
        if not 1 <= n <= MAX_STEPS:
            raise UserError(f"--steps: {n} is outside 1..{MAX_STEPS}")
    if args.n_iter is not None and args.n_iter < 1:
        raise UserError(f"--n-iter: must be at least 1, got {args.n_iter}")
    check_feature_set(args.feature_set)
    demos = load_demos(args.demos)
    writable_folder(args.out, "--out")  # before training: a folder it cannot write loses nothing
    print(f"{len(demos)} demonstrations from {args.demos}")

    written: list[Path] = []
    for n in steps:
        params = dict(n_steps=n, feature_set=args.feature_set, refine=args.refine,
                      random_state=args.seed, cost=args.cost, safety=args.safety,
                      train_safety=args.train_safety)
        if args.n_iter is not None:
            params["n_iter"] = args.n_iter
        model = Learch(**params)
        with tqdm(total=model.n_iter, desc=f"N={n}", unit="iter", file=sys.stderr,
                  disable=None, leave=False) as bar:
            try:
                model.fit(demos, callback=lambda record: bar.update(1))
            except NoTrainingInstances as error:
                raise UserError(f"{args.demos}: N={n}: {error}") from None
        last = model.history_[-1] if model.history_ else None
        if last is None:
            print(f"N={n}: no iterations recorded")
        else:
            print(
                f"N={n}: classifier error {last.classifier_error:.3f}, "
                f"error with loss {last.error_with_loss:.3f}, "
                f"error without loss {last.error_without_loss:.3f} "
                f"({len(model.history_)} iterations, {last.n_instances} instances)"
            )
        path = args.out / f"learch-N{n}.json"
        model.save(path)
        written.append(path)

    if args.baseline:
        from learch.learn.baseline import BehaviourCloning

        baseline = BehaviourCloning(feature_set=args.feature_set, random_state=args.seed)
        baseline.fit(demos)
        print(f"baseline: agreement with the demonstrations {baseline.training_agreement_:.3f} "
              f"on {baseline.n_examples_} worlds")
        path = args.out / "baseline.json"
        baseline.save(path)
        written.append(path)

    for path in written:
        print(f"wrote {path}")
    return 0
