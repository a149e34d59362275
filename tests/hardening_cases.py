"""What the tests of bad input share (tests/test_hardening*.py): a small world, a creation
time, the one-line error checks, a demonstration of stop commands."""

from __future__ import annotations

import re

import pytest

from learch.core.scenario import ScenarioError, load_scenario, parse_scenario
from learch.demos.files import Demonstration, DemonstrationError, dumps, loads

CREATED = "2024-05-06T07:08:09+00:00"

SMALL = """\
name: small
map: |
  ......
  ......
  ......
robot: [0, 0]
waypoints: [[5, 2]]
horizon: 20
agents:
  - name: walker
    start: [3, 1]
    motion: {type: script, moves: LR, loop: true}
"""


def scenario_error(text: str | bytes, match: str) -> str:
    with pytest.raises(ScenarioError, match=match) as info:
        parse_scenario(text, source="bad.yaml")
    message = str(info.value)
    assert message.startswith("bad.yaml: ") and "\n" not in message and len(message) < 300
    return message


def demo_error(data: str | bytes, match: str, **kwargs) -> str:
    with pytest.raises(DemonstrationError, match=match) as info:
        loads(data, name="d.yaml", **kwargs)
    message = str(info.value)
    assert message.startswith("d.yaml: ") and "\n" not in message and len(message) < 300
    return message


def stops(scenario_name: str, count: int) -> bytes:
    """A demonstration file of ``count`` stop commands (its replay checks filled in)."""
    demo = Demonstration(scenario=load_scenario(scenario_name), start=(0, 0),
                         commands=("stop",) * min(count, 1), source="human", created=CREATED)
    text = dumps(demo).decode()
    text = re.sub(r'^commands: .*$', f'commands: "{"S" * count}"', text, flags=re.M)
    text = re.sub(r"^teacher_ticks: .*$", f"teacher_ticks: {count}", text, flags=re.M)
    outcome = "failure" if count >= demo.scenario.horizon else "unfinished"
    text = re.sub(r"^outcome: .*$", f'outcome: "{outcome}"', text, flags=re.M)
    return re.sub(r"^ticks: .*$", f"ticks: {count}", text, flags=re.M).encode()
