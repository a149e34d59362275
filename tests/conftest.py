"""Shared fixtures: small scenarios built from YAML text."""

from __future__ import annotations

import textwrap

import pytest

from learch.core.scenario import Scenario, parse_scenario


def make_scenario(text: str, source: str = "test.yaml") -> Scenario:
    """A scenario from (indented) YAML text; errors name ``source``."""
    return parse_scenario(textwrap.dedent(text), source=source)


@pytest.fixture
def scenario_from():
    """``scenario_from(yaml_text)``: parse a scenario written inline in a test."""
    return make_scenario


@pytest.fixture
def open_room() -> Scenario:
    """A 5x5 room without obstacles or agents, robot at (0, 0), one waypoint at (4, 4)."""
    return make_scenario(
        """
        name: open-room
        map: |
          .....
          .....
          .....
          .....
          .....
        robot: [0, 0]
        waypoints: [[4, 4]]
        horizon: 50
        """
    )
