"""Shared fixtures: small scenarios built from YAML text, and headless Chromium for the browser
tests."""

from __future__ import annotations

import os
import textwrap

import pytest

from learch.core.scenario import Scenario, parse_scenario


@pytest.fixture(autouse=True)
def app_logger_restored():
    """``serve`` (run in-process by some tests) sends the ``app`` loggers to stderr and stops
    their propagation for the process; put them back after every test, so that a later test's
    ``caplog`` sees their records whatever ran before it."""
    import logging

    logger = logging.getLogger("learch_app")
    handlers, level, propagate = list(logger.handlers), logger.level, logger.propagate
    yield
    logger.handlers[:] = handlers
    logger.setLevel(level)
    logger.propagate = propagate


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


@pytest.fixture(scope="module")
def browser():
    """Debian's headless Chromium through playwright; without it the browser tests skip,
    except under ``CI=true``, where they fail."""
    from learch_app.screenshots import browser_missing, launch

    missing = browser_missing()
    if missing:
        if os.environ.get("CI") == "true":
            pytest.fail(f"browser tests must run in CI: {missing}")
        pytest.skip(missing)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = launch(playwright)
        yield browser
        browser.close()
