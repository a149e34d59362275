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
MAX_AGENTS = 400
"""Agents of a scenario: one per 100 cells of the largest map (200 x 200), so the largest world
`bench --scale` measures (S = 200, 200 agents) is inside with room to spare."""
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

# Model files (checked by learch.learn.model_file and learch.learn.model_limits): the largest
# model training can make and a file may hold. Training stops at them (``Learch`` refuses
# parameters beyond them and an iteration that would pass them), so every model it makes loads
# again.

MAX_ITERATIONS = 10_000
"""Iterations of a model's history (over ``fit`` and every ``partial_fit``); its rounds, one
per updating iteration, are at most as many. The app adds 10 per demonstration."""
MAX_STUMPS = 1_000
"""``n_stumps``: AdaBoost stumps per round (a step-shared round holds them once per step)."""
MAX_TOTAL_STUMPS = 100_000
"""Stumps of all rounds together (acting costs grow with them)."""
MAX_STEP_SIZE = 100.0
"""``step_size``, and so every round's ``eta``: one round moves ``S`` by at most ``eta`` per step
(``N * eta`` for the step-shared cost), within ``MAX_LOG_COST`` at N = 5."""
MAX_STEP_DIM = 1_000
"""Features per step (the largest feature set of the largest scenario has about 100)."""
MAX_LOG_COST = 700.0
"""Largest ``|S|`` a model may reach for any features: ``exp(700)`` is about ``1e304``, inside
float64 (which overflows past ``exp(709.78)``)."""
MAX_THRESHOLD = 1e6
"""Largest ``|threshold|`` of a stump (features are at most 10 in magnitude)."""
MAX_COUNT = 10**12
"""Largest count in a model file (instances, pairs, examples)."""
MAX_MODEL_NODES = 1_200_000
"""Values (keys included) of one model file, counted before it is parsed."""
