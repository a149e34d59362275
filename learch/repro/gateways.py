"""Figs. 4 and 5: the gateways, joint collision avoidance and lining (paper 3.4).

Each gateway is learned from demonstrations in one style (``smooth`` bypasses the yielding
agents of Fig. 4, ``lining`` follows the movers of Fig. 5) and tested from its first start,
which no demonstration starts from. :func:`gateway_run` is one gateway as a unit of work
returning plain data (:mod:`learch.repro.units`); :func:`gateway_record` replays its commands
into the record.
"""

from __future__ import annotations

from learch.core.scenario import load_scenario
from learch.core.world import initial_world, rollout
from learch.evaluation.episodes import rollout_policy
from learch.repro.records import GatewayResult
from learch.repro.settings import GATEWAYS, HUMAN_NOISE, SEED, Progress, Sizes, quiet
from learch.repro.training import bundled_demonstrations, fit


def gateway_run(sizes: Sizes, figure: int, progress: Progress = quiet) -> dict:
    """Train on a gateway's demonstrations in one style, test from the held-out start.

    The test start is the scenario's default (first) start; the others are training starts.
    One-step greedy learner with the scenario's default feature set (paper 3.3). Returns the
    figure, the starts and the learned policy's and the demonstrator's commands from the test
    start.
    """
    from learch.expert.demonstrator import Demonstrator
    from learch.learn.features import default_feature_set

    _, name, style = {g[0]: g for g in GATEWAYS}[figure]
    scenario = load_scenario(name)
    starts = [tuple(s) for s in scenario.starts]
    test, train = starts[0], tuple(starts[1:])
    demos = list(bundled_demonstrations(name, train, style=style, noise=0.0, repeats=1))
    if sizes.gateway_repeats > 1:
        demos += bundled_demonstrations(name, train, style=style, noise=HUMAN_NOISE / 2,
                                        repeats=sizes.gateway_repeats - 1, seed=SEED + 1)
    learner = fit(demos, n_steps=1, feature_set=default_feature_set(scenario),
                  n_iter=sizes.gateway_iter, refine="auto", loss="manhattan",
                  label=f"Fig. {figure} {name}", progress=progress)
    episode = rollout_policy(learner, scenario, test)
    demo = Demonstrator(style=style, noise=0.0).demonstrate(scenario, start=test, seed=SEED)
    return {"figure": figure, "start": list(test), "train_starts": [list(s) for s in train],
            "commands": list(episode.commands), "demo_commands": list(demo.commands)}


def gateway_record(run: dict) -> GatewayResult:
    """The record of :func:`gateway_run`'s result, its worlds replayed from the commands."""
    _, name, style = {g[0]: g for g in GATEWAYS}[run["figure"]]
    scenario = load_scenario(name)
    start = tuple(run["start"])
    worlds = rollout(initial_world(scenario, start), run["commands"])
    demo_worlds = rollout(initial_world(scenario, start), run["demo_commands"])
    return GatewayResult(
        figure=run["figure"], scenario=scenario, style=style, start=start,
        train_starts=[tuple(s) for s in run["train_starts"]], worlds=worlds,
        commands=list(run["commands"]), demo_commands=list(run["demo_commands"]),
        success=worlds[-1].done, collisions=worlds[-1].collisions,
        demo_collisions=demo_worlds[-1].collisions,
    )


def figs4_5_gateways(sizes: Sizes, progress: Progress = quiet) -> list[GatewayResult]:
    """Figs. 4 and 5: every gateway of :data:`~learch.repro.settings.GATEWAYS`, in order."""
    return [gateway_record(gateway_run(sizes, figure, progress)) for figure, _, _ in GATEWAYS]
