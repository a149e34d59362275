"""The help signal on the generated families: thresholds chosen on validation starts of the
training worlds, precision and recall reported on held-out tests (docs/design.md §8; issue 16, item 3).

The worlds and seeds are those of "Beyond the paper" (:mod:`learch.repro.beyond`): training
worlds are seeds ``0 .. K-1`` of each family, each with ``demos`` demonstrations by the scripted
demonstrator (``Demonstrator("smooth", noise=0.1)``, standing in for a person), validated from
their validation starts and validation waypoints; held-out worlds (the bundled
``<family>-heldout`` and seeds ``100 ..``) are trained on their own demonstrations and tested
from held-out starts and with held-out waypoints, never their listed starts. The policies are
those the page offers (:data:`POLICIES`). Novelty is measured against the training steps of the
policy's own demonstrations (:func:`learch.teach.help.training_features`).
"""

from __future__ import annotations

from typing import Any, Mapping

from learch.repro.beyond import (HELDOUT_STARTS_SEED, QUICK, VALIDATION_SEED, BeyondSizes,
                                 expert_demos, validation_variants)
from learch.repro.beyond_policies import make_policy
from learch.repro.beyond_worlds import (heldout_worlds, training_worlds, validation_starts,
                                        waypoint_variant)
from learch.repro.beyond import VARIANT_SEED
from learch.repro.settings import Progress, quiet
from learch.teach.help import training_features
from learch.teach.help_scores import candidates_csv, choose_thresholds, markdown, traces

POLICIES: dict[str, str] = {
    "N=1": "learch:1",
    "N=5": "learch:5",
    "N=5 shield": "learch:5,shield",
    "adaptive": "adaptive:1/5,rule=progress,shield,patience=2",
}
"""The policies of the page: LEARCH as trained and under the shield, and the adaptive policy
with the rule the page uses (``learch_app.policies.Adaptive``)."""


def _features(policy, demos):
    model = policy.models[max(policy.models)] if hasattr(policy, "models") else policy
    return training_features(model, demos)


def _world_traces(world, tests, configs, sizes, progress, out):
    demos = expert_demos(world.scenario, sizes.demos)
    for label, config in configs.items():
        progress(f"help signal: {label} on {world.name}")
        policy = make_policy(config, demos, label)
        features = _features(policy, demos)
        for scenario, starts in tests:
            out.setdefault(label, []).extend(
                traces(policy, scenario, starts, features, sizes.max_ticks, label))


def validation_traces(configs: Mapping[str, Any] = POLICIES,
                      sizes: BeyondSizes = QUICK, progress: Progress = quiet) -> dict:
    """label -> traces from the validation starts and waypoints of the training worlds."""
    out: dict = {}
    for world in training_worlds(sizes.worlds, sizes.families):
        tests = [(world.scenario, validation_starts(world.scenario, sizes.validation_starts,
                                                    VALIDATION_SEED))]
        tests += [(v, list(v.starts)) for v in validation_variants(world,
                                                                   sizes.validation_variants)]
        _world_traces(world, tests, configs, sizes, progress, out)
    return out


def heldout_traces(configs: Mapping[str, Any] = POLICIES,
                   sizes: BeyondSizes = QUICK, progress: Progress = quiet) -> dict:
    """label -> traces from held-out starts and held-out waypoints of the held-out worlds."""
    out: dict = {}
    for world in heldout_worlds(sizes.heldout_worlds, sizes.families):
        variant = waypoint_variant(world, VARIANT_SEED)
        tests = [(world.scenario, validation_starts(world.scenario, sizes.heldout_starts,
                                                    HELDOUT_STARTS_SEED)),
                 (variant, list(variant.starts))]
        _world_traces(world, tests, configs, sizes, progress, out)
    return out


CANDIDATES_CSV = "help_signal_candidates.csv"
"""Every candidate's validation score, beside help_signal.md (which shows the top rows)."""


def help_signal_report(configs: Mapping[str, Any] = POLICIES,
                       sizes: BeyondSizes = QUICK, progress: Progress = quiet,
                       candidates: list | None = None) -> str:
    """Choose the thresholds on validation traces (pooled over the policies) and report them
    on held-out traces: the markdown of :func:`learch.teach.help_scores.markdown`.
    ``candidates``: a list that receives every candidate, ranked (for the CSV)."""
    validation = validation_traces(configs, sizes, progress)
    pooled = [t for label in validation for t in validation[label]]
    chosen, ranked = choose_thresholds(pooled)
    if candidates is not None:
        candidates.extend(ranked)
    heldout = heldout_traces(configs, sizes, progress)
    return markdown(chosen, ranked, heldout,
                    csv_name=CANDIDATES_CSV if candidates is not None else None)


def main(argv=None) -> int:
    """``python -m learch.repro.help_signal --out DIR [--policy LABEL ...]``: writes
    ``DIR/help_signal.md`` (the validation candidates' table, the chosen thresholds, their
    held-out precision and recall) with the QUICK sizes of "Beyond the paper"."""
    import argparse
    import dataclasses
    import sys
    from pathlib import Path

    from learch.core.fileio import write_atomic

    parser = argparse.ArgumentParser(prog="python -m learch.repro.help_signal")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--policy", nargs="+", default=list(POLICIES), choices=list(POLICIES))
    parser.add_argument("--families", nargs="+", default=None)
    args = parser.parse_args(argv)
    sizes = QUICK if args.families is None else dataclasses.replace(
        QUICK, families=tuple(args.families))
    configs = {label: POLICIES[label] for label in args.policy}

    def progress(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    ranked: list = []
    body = help_signal_report(configs, sizes, progress, candidates=ranked)
    head = ["## The help signal: thresholds chosen on validation, scored on held-out tests", "",
            "The scripted demonstrator (smooth, noise 0.1) stands in for the teacher who "
            "demonstrated. Sizes: families " + ", ".join(sizes.families) + f"; {sizes.worlds} "
            f"training world per family (seeds 0..{sizes.worlds - 1}) with {sizes.demos} "
            f"demonstrations, validated from {sizes.validation_starts} validation starts and "
            f"{sizes.validation_variants} validation waypoint variant; held-out: the bundled "
            f"`<family>-heldout` worlds from {sizes.heldout_starts} held-out starts and their "
            f"held-out waypoint variant; episodes cut at {sizes.max_ticks} ticks; policies "
            + ", ".join(configs) + ". Generated by `python -m learch.repro.help_signal --out "
            f"{args.out}"
            + (" --families " + " ".join(args.families) if args.families else "")
            + " --policy " + " ".join(f'"{p}"' if " " in p else p for p in configs)
            + "`. The thresholds are chosen on the validation traces "
            "(pooled over the policies) only; the held-out rows only report.", "", ""]
    args.out.mkdir(parents=True, exist_ok=True)
    print(write_atomic(args.out / CANDIDATES_CSV, candidates_csv(ranked)))
    path = write_atomic(args.out / "help_signal.md", "\n".join(head) + body)
    print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())


__all__ = ["CANDIDATES_CSV", "POLICIES", "heldout_traces", "help_signal_report", "main", "validation_traces"]
