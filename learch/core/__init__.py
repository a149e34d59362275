"""The world and its files: grid world, scenarios, typed field checks, user errors, atomic writes.

docs/design.md §1. The bottom layer: imports nothing else of ``learch`` (only numpy, pyyaml and the
standard library). ``world.step`` is pure; ``scenario`` reads and checks YAML worlds.
"""

from learch.core.errors import UserError
from learch.core.fileio import write_atomic
from learch.core.scenario import Scenario, ScenarioError, bundled_names, load_scenario, parse_scenario
from learch.core.world import (
    COMMANDS,
    Agent,
    InvalidCommand,
    InvalidStart,
    Position,
    World,
    initial_world,
    rollout,
    step,
    valid_commands,
)

__all__ = [
    "COMMANDS", "Agent", "InvalidCommand", "InvalidStart", "Position", "Scenario", "ScenarioError",
    "UserError", "World", "bundled_names", "initial_world", "load_scenario", "parse_scenario",
    "rollout", "step", "valid_commands", "write_atomic",
]
