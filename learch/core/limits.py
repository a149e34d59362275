"""The largest scenario and demonstration learch-nav loads (docs/scenarios.md, "Limits").

Each limit is checked before any work that grows with it, so that the largest file within all
of them still loads in a fraction of a second and a few megabytes; beyond one, the loader
refuses the file with a one-line error. The largest worlds made here (the bundled ones, the
generated families of :mod:`learch.repro.families`: 25x20, 10 agents, horizon 300) are far
inside. File-level limits (bytes, nesting, values, digits) are in :mod:`learch.core.parsing`.
"""

MAX_WIDTH = 200
"""Map columns."""
MAX_HEIGHT = 200
"""Map rows."""
MAX_AGENTS = 100
MAX_HORIZON = 1_000
"""Ticks of an episode; a demonstration has at most its scenario's horizon of commands."""
MAX_WAYPOINTS = 100
MAX_STARTS = 1_000
MAX_SCRIPT = 1_000
"""Move letters of one agent script (spaces aside)."""
MAX_NAME = 100
"""Characters of a scenario's or an agent's name."""
MAX_PATH = 1_024
"""Characters of a scenario path recorded in a demonstration (each part at most 255)."""
