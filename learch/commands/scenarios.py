"""``learch-nav scenarios``: one line per bundled scenario, its name and description."""

from __future__ import annotations

import argparse

from learch.core.scenario import bundled_names, load_scenario


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "scenarios",
        help="list the bundled scenarios",
        description="List the bundled scenarios, one line each: name and description.",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    scenarios = [load_scenario(name) for name in bundled_names()]
    width = max((len(s.name) for s in scenarios), default=0)
    for scenario in scenarios:
        print(f"{scenario.name:<{width}}  {scenario.description}")
    return 0
