"""Figs. 4 and 5: the gateways, joint collision avoidance and lining (paper 3.4).

Each gateway is learned from demonstrations in one style (``smooth`` bypasses the yielding
agents of Fig. 4, ``lining`` follows the movers of Fig. 5) and tested from its first start,
which no demonstration starts from.
"""

from __future__ import annotations

from learch.core.scenario import load_scenario
from learch.evaluation.episodes import rollout_policy
from learch.repro.records import GatewayResult
from learch.repro.settings import GATEWAYS, HUMAN_NOISE, SEED, Progress, Sizes, quiet
from learch.repro.training import demonstrate, fit


def figs4_5_gateways(sizes: Sizes, progress: Progress = quiet) -> list[GatewayResult]:
    """Figs. 4 and 5: train on a gateway's demonstrations in one style, test from a held-out start.

    The test start is the scenario's default (first) start; the others are training starts.
    One-step greedy learner with the scenario's default feature set (paper 3.3).
    """
    from learch.expert.demonstrator import Demonstrator
    from learch.learn.features import default_feature_set

    results = []
    for figure, name, style in GATEWAYS:
        scenario = load_scenario(name)
        starts = [tuple(s) for s in scenario.starts]
        test, train = starts[0], starts[1:]
        demos = demonstrate(scenario, train, style=style, noise=0.0, repeats=1)
        if sizes.gateway_repeats > 1:
            demos += demonstrate(scenario, train, style=style, noise=HUMAN_NOISE / 2,
                                 repeats=sizes.gateway_repeats - 1, seed=SEED + 1)
        learner = fit(demos, n_steps=1, feature_set=default_feature_set(scenario),
                      n_iter=sizes.gateway_iter, refine="auto", loss="manhattan",
                      label=f"Fig. {figure} {name}", progress=progress)
        worlds = rollout_policy(learner, scenario, test).worlds()
        demo = Demonstrator(style=style, noise=0.0).demonstrate(scenario, start=test, seed=SEED)
        results.append(GatewayResult(
            figure=figure, scenario=scenario, style=style, start=test, train_starts=train,
            worlds=worlds, commands=[w.last_command for w in worlds[1:]],
            demo_commands=list(demo.commands), success=worlds[-1].done,
            collisions=worlds[-1].collisions, demo_collisions=demo.worlds()[-1].collisions,
        ))
    return results
