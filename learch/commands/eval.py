"""``learch-nav eval``: roll policies out on scenarios and report the metrics of DESIGN §5.

Policies: LEARCH model files and behaviour-cloning files (``--model``, told apart by their
content), and the scripted demonstrator as a reference row (``--policy demonstrator`` or
``demonstrator:<style>``). One result per policy and scenario: per-episode means of success,
collisions, avoidable collisions (those some valid command would have escaped at their tick),
direction changes, stuck and ticks (see :mod:`learch.evaluation.episodes`); with ``--demos``
also the first-command agreement with those demonstrations of the same scenario.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from learch.core.errors import UserError
from learch.evaluation.episodes import DEFAULT_STUCK_TICKS, evaluate, first_command_agreement


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "eval",
        help="evaluate trained models (and the demonstrator) on scenarios",
        description="Roll each policy out on each scenario and report success, collisions, "
        "avoidable collisions, direction changes, stuck rate and ticks (per-episode means).",
    )
    parser.add_argument("--model", nargs="+", default=[], type=Path, metavar="FILE",
                        help="LEARCH or behaviour-cloning model files")
    parser.add_argument("--policy", action="append", default=[], metavar="NAME",
                        help="a built-in policy: demonstrator, demonstrator:<style>, adaptive "
                        "(N chosen online from the given LEARCH models, with the rule chosen on "
                        "validation data: the progress escape after 2 ticks without progress) "
                        "or adaptive:low (the N=1 model after 8 ticks without progress); "
                        "repeatable")
    parser.add_argument("--safety", choices=("shield", "off"), default=None,
                        help="how LEARCH models act: shield (the cheapest plan among the "
                        "fewest-collision ones) or off (the paper's plain argmin); default: "
                        "what each model was trained with")
    parser.add_argument("--scenario", nargs="+", required=True, metavar="X",
                        help="bundled scenario names or scenario files")
    parser.add_argument("--episodes", type=int, default=None, metavar="K",
                        help="episodes per scenario (default: one per start)")
    parser.add_argument("--starts", nargs="+", default=None, metavar="X,Y",
                        help="explicit start cells (held-out starts), cycled over the episodes")
    parser.add_argument("--seed", type=int, default=0,
                        help="rotates which start comes first (default 0)")
    parser.add_argument("--max-ticks", type=int, default=None, metavar="T",
                        help="episode length limit (default: the scenario's horizon)")
    parser.add_argument("--stuck-ticks", type=int, default=DEFAULT_STUCK_TICKS, metavar="K",
                        help=f"ticks without progress that count as stuck (default {DEFAULT_STUCK_TICKS})")
    parser.add_argument("--demos", type=Path, default=None, metavar="DIR",
                        help="also report first-command agreement with these demonstrations")
    parser.add_argument("--json", action="store_true", help="print a JSON object instead of a table")
    parser.set_defaults(func=run)


# --------------------------------------------------------------------------------------------


def parse_start(text: str) -> tuple[int, int]:
    parts = text.replace("[", "").replace("]", "").split(",")
    try:
        x, y = (int(p) for p in parts)
    except ValueError:
        raise UserError(f"--starts: expected a cell X,Y of two integers, got {text!r}") from None
    return (x, y)


def load_model(path: Path):
    """A LEARCH or behaviour-cloning model from ``path`` (told apart by the file's content),
    the file read and parsed once (:func:`learch.learn.model_file.read_document`)."""
    from learch.learn.baseline import BehaviourCloning, is_baseline_file
    from learch.learn.learner import Learch
    from learch.learn.model_file import read_document

    try:
        found = path.is_file()
    except OSError:  # e.g. a name too long: the reader names the problem
        found = True
    if not found:
        raise UserError(f"{path}: --model: no such file")
    doc = read_document(path)
    if is_baseline_file(doc):
        return BehaviourCloning.from_dict(doc, source=str(path))
    return Learch.from_document(doc, str(path))


ADAPTIVE_RULES = {"adaptive": ("progress", "PROGRESS_PATIENCE"),
                  "adaptive:low": ("low", "DEFAULT_PATIENCE")}
"""``--policy`` name -> (escape, patience) of :class:`learch.learn.adaptive.AdaptivePolicy`."""


def make_adaptive(name: str, models: list, safety: str | None):
    """The adaptive policy ``name`` over the LEARCH models given with ``--model`` (lowest and
    highest N)."""
    from learch.learn import Learch, adaptive

    by_n = {int(m.n_steps): m for m in models if isinstance(m, Learch)}
    if len(by_n) < 2:
        raise UserError(f"--policy {name}: give --model files of LEARCH models for at least two "
                        f"values of N (got N={sorted(by_n) or 'none'})")
    escape, patience = ADAPTIVE_RULES[name]
    return adaptive.AdaptivePolicy(by_n, low=min(by_n), high=max(by_n), safety=safety,
                                   escape=escape, patience=getattr(adaptive, patience))


def make_policy(name: str):
    from learch.expert.demonstrator import STYLES, Demonstrator

    kind, _, style = name.partition(":")
    if kind != "demonstrator":
        raise UserError(f"--policy: unknown policy {name!r} (use demonstrator, "
                        "demonstrator:<style>, adaptive or adaptive:low)")
    if style and style not in STYLES:
        raise UserError(f"--policy: unknown demonstrator style {style!r} (styles: {', '.join(STYLES)})")
    return Demonstrator(style) if style else Demonstrator()


def describe(policy, label: str) -> dict:
    from learch.learn.baseline import BehaviourCloning

    if isinstance(policy, BehaviourCloning):
        return {"model": label, "kind": "behaviour-cloning", "n_steps": 1,
                "feature_set": policy.feature_set_}
    if type(policy).__name__ == "Demonstrator":
        return {"model": label, "kind": "demonstrator", "n_steps": None, "feature_set": None}
    if type(policy).__name__ == "AdaptivePolicy":
        return {"model": label, "kind": "adaptive", "n_steps": "auto", "feature_set": None,
                "safety": policy.safety, "steps": sorted(policy.models),
                "escape": policy.escape, "patience": policy.patience}
    return {"model": label, "kind": "learch", "n_steps": int(policy.n_steps),
            "feature_set": getattr(policy, "feature_set_", None) or policy.feature_set,
            "safety": policy.safety}


def _finite(value):
    """NaN and infinities become ``null`` in the JSON output."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run(args: argparse.Namespace) -> int:
    from learch.core.scenario import load_scenario

    if not args.model and not args.policy:
        raise UserError("give at least one --model FILE or --policy demonstrator")
    if args.episodes is not None and args.episodes < 1:
        raise UserError(f"--episodes: must be at least 1, got {args.episodes}")
    if args.max_ticks is not None and args.max_ticks < 1:
        raise UserError(f"--max-ticks: must be at least 1, got {args.max_ticks}")
    if args.stuck_ticks < 1:
        raise UserError(f"--stuck-ticks: must be at least 1, got {args.stuck_ticks}")
    starts = None if args.starts is None else [parse_start(s) for s in args.starts]
    scenarios = [load_scenario(name) for name in args.scenario]
    for scenario in scenarios:
        for start in starts or ():
            if not scenario.is_free(start):
                raise UserError(f"--starts: cell {list(start)} is not a free cell of scenario "
                                f"{scenario.name!r}")
    policies = [(str(path), load_model(path)) for path in args.model]
    if args.safety is not None:
        for _, model in policies:
            if hasattr(model, "safety"):
                model.set_params(safety=args.safety)
    models = [model for _, model in policies]
    policies += [(name, make_adaptive(name, models, args.safety) if name in ADAPTIVE_RULES
                  else make_policy(name)) for name in args.policy]
    demos = []
    if args.demos is not None:
        from learch.commands.train import load_demos

        demos = load_demos(args.demos)

    results = []
    for label, policy in policies:
        for scenario in scenarios:
            summary = evaluate(policy, scenario, starts=starts, episodes=args.episodes,
                               seed=args.seed, max_ticks=args.max_ticks,
                               stuck_ticks=args.stuck_ticks)
            entry = describe(policy, label)
            entry.update(summary.to_dict())
            if args.demos is not None:
                own = [d for d in demos if d.scenario.content_hash == scenario.content_hash]
                agreement = first_command_agreement(policy, own)
                entry["agreement"] = _finite(agreement.rate)
                entry["agreement_states"] = agreement.total
            results.append({k: _finite(v) for k, v in entry.items()})

    if args.json:
        json.dump({"results": results, "stuck_ticks": args.stuck_ticks, "seed": args.seed},
                  sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print_table(results, with_agreement=args.demos is not None)
    return 0


def print_table(results: list[dict], with_agreement: bool = False) -> None:
    columns = [("model", "model"), ("N", "n_steps"), ("scenario", "scenario"),
               ("episodes", "episodes"), ("success", "success_rate"),
               ("collisions", "collisions"), ("avoidable", "avoidable_collisions"),
               ("turns", "direction_changes"),
               ("stuck", "stuck_rate"), ("ticks", "ticks"), ("waypoints", "waypoints")]
    if with_agreement:
        columns.append(("agreement", "agreement"))

    def cell(value) -> str:
        if value is None:
            return "-"
        if isinstance(value, float):
            return f"{value:.2f}"
        return str(value)

    rows = [[cell(r.get(key)) for _, key in columns] for r in results]
    widths = [max(len(title), *(len(row[i]) for row in rows)) for i, (title, _) in enumerate(columns)]
    print("  ".join(title.ljust(w) for (title, _), w in zip(columns, widths)))
    for row in rows:
        print("  ".join(value.ljust(w) for value, w in zip(row, widths)))
