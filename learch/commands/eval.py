"""``learch-nav eval``: roll policies out on scenarios and report the metrics of docs/design.md §5.

Policies: LEARCH model files and behaviour-cloning files (``--model``, told apart by their
content), and named policies (``--policy``, a :class:`learch.policies.PolicySpec` label: the
scripted demonstrator as a reference row, ``demonstrator:<style>``, the adaptive policy over the
given models, or a given model under other settings). One result per policy and scenario: per-episode means of success,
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

from learch.commands.common import load_demos, load_policy_model, parse_start, policy_spec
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
                        help="a named policy (learch.policies): demonstrator, "
                        "demonstrator:<style>, adaptive (N chosen online from the lowest and "
                        "highest N of the given LEARCH models, with the rule chosen on "
                        "validation data: the progress escape after 2 ticks without progress), "
                        "adaptive:low (the N=1 model after 8 ticks without progress), or a "
                        "given model under other settings, e.g. learch:5,shield or "
                        "adaptive:1/5,shield,patience=8; repeatable")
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


def build_named(spec, name: str, loaded: list, safety: str | None):
    """The policy of ``--policy name`` over the ``(spec, model)`` pairs given with ``--model``:
    a LEARCH or adaptive spec takes the LEARCH models by N (acting with ``--safety`` when the
    name sets no safety), the baseline the behaviour-cloning file."""
    import dataclasses

    from learch.policies import MissingModel, PolicyKind, build

    by_kind: dict = {}
    for model_spec, model in loaded:
        by_kind.setdefault(model_spec.kind, {})[model_spec.n or 1] = model
    if spec.learned and spec.safety is None:
        spec = dataclasses.replace(spec, safety=safety)
    learned = by_kind.get(PolicyKind.LEARCH, {})
    if spec.kind is PolicyKind.ADAPTIVE and not spec.horizons and len(learned) < 2:
        raise UserError(f"--policy {name}: give --model files of LEARCH models for at least two "
                        f"values of N (got N={sorted(learned) or 'none'})")
    kind = PolicyKind.LEARCH if spec.learned else spec.kind
    try:
        return build(spec, models=by_kind.get(kind, {}))
    except MissingModel as error:
        raise UserError(f"--policy {name}: {error} (give it with --model)") from None


def describe(spec, policy, label: str, model=None) -> dict:
    """The row's description of ``policy`` built from ``spec`` (over ``model``, if one file's)."""
    from learch.policies import PolicyKind

    if spec.kind is PolicyKind.BASELINE:
        return {"model": label, "kind": "behaviour-cloning", "n_steps": 1,
                "feature_set": policy.feature_set_}
    if spec.kind is PolicyKind.DEMONSTRATOR:
        return {"model": label, "kind": "demonstrator", "n_steps": None, "feature_set": None}
    if spec.kind is PolicyKind.ADAPTIVE:
        return {"model": label, "kind": "adaptive", "n_steps": "auto", "feature_set": None,
                "safety": policy.safety, "steps": sorted(policy.models),
                "escape": policy.escape, "patience": policy.patience}
    model = policy if model is None else model
    return {"model": label, "kind": "learch", "n_steps": int(model.n_steps),
            "feature_set": getattr(model, "feature_set_", None) or model.feature_set,
            "safety": policy.safety or model.safety}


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
    from learch.policies import build

    loaded = [load_policy_model(path, args.safety) for path in args.model]
    policies = [(str(path), spec, build(spec, models={spec.n or 1: model}), model)
                for path, (spec, model) in zip(args.model, loaded)]
    for name in args.policy:
        spec = policy_spec(name)
        policy = build_named(spec, name, loaded, args.safety)
        policies.append((name, spec, policy, getattr(policy, "model", None)))
    demos = []
    if args.demos is not None:
        demos = load_demos(args.demos)

    results = []
    for label, spec, policy, model in policies:
        for scenario in scenarios:
            summary = evaluate(policy, scenario, starts=starts, episodes=args.episodes,
                               seed=args.seed, max_ticks=args.max_ticks,
                               stuck_ticks=args.stuck_ticks)
            entry = describe(spec, policy, label, model)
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
    from learch.evaluation.episodes import METRICS

    columns = [("model", "model"), ("N", "n_steps"), ("scenario", "scenario"),
               ("episodes", "episodes")] + [(metric.title, metric.name) for metric in METRICS]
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
