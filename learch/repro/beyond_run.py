"""The "Beyond the paper" part of ``learch-nav reproduce`` (docs/design.md §7): which options, and how
they do on worlds never used to choose them.

* :data:`CANDIDATES` are scored on *validation* starts and *validation* waypoints of the
  *training* worlds only (:func:`learch.repro.beyond.validation_tables`); these tables are how
  the options were compared, and they are published as they are.
* :data:`HELDOUT_POLICIES` are then run on the held-out worlds (the three bundled
  ``*-heldout`` worlds and generated ones), on their starts, held-out starts and held-out
  waypoints (:func:`learch.repro.beyond.heldout_table`).
* Fig. 11's claim (N=5 gets trapped less than N=1) is stated for two data regimes with the
  paper's method (:func:`learch.repro.beyond.trap_verdict`).

The paper's method is ``safety="off"`` and the step-indexed cost; every other row names what it
changes.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Callable

from dataclasses import replace

from learch.core.fileio import write_atomic
from learch.policies import PAPER, ROUTE_TURN, SAFE, SAFE_ADAPTIVE, PolicyKind, PolicySpec
from learch.repro import beyond

PROGRESS = "adaptive N (1/5, progress escape, patience 2), shield, shared cost, route goal + turn"
"""The adaptive policy whose stalls end in a committed plan that progresses
(:class:`learch.learn.adaptive.AdaptivePolicy`, ``escape="progress"``; patience chosen on
validation waypoints and starts of the training worlds): :data:`learch.policies.SAFE_ADAPTIVE`."""

_SHIELD = PolicySpec(PolicyKind.LEARCH, n=5, safety="shield")
_ROUTE_TURN_ADAPTIVE = replace(SAFE_ADAPTIVE, rule="low")

CANDIDATES: dict[str, PolicySpec] = {
    "paper (indexed cost, geodesic goal, no shield)": PAPER,
    "+ shield": _SHIELD,
    "+ shield, shared cost": replace(_SHIELD, options={"cost": "shared"}),
    "+ shield, shared cost, route goal + turn": SAFE,
    "+ shield, shared cost, route goal + turn + collision": replace(
        SAFE, options={**dict(SAFE.options), "feature_set": ROUTE_TURN + "+collision"}),
    "+ shield, shared cost, route goal + turn, collision-free training": replace(
        SAFE, options={**dict(SAFE.options), "train_safety": "filter"}),
    "adaptive N (1/5, patience 8), shield, shared cost, route goal + turn": _ROUTE_TURN_ADAPTIVE,
    "adaptive N (1/5, progress escape, patience 8), shield, shared cost, route goal + turn":
        replace(SAFE_ADAPTIVE, patience=8),
    PROGRESS: SAFE_ADAPTIVE,
}
"""Options compared on validation starts (all at N=5 unless adaptive); the one chosen is
:data:`learch.policies.SAFE` (and :data:`~learch.policies.SAFE_ADAPTIVE` over N = 1 and 5)."""

HELDOUT_POLICIES: dict[str, PolicySpec] = {
    "N=1 (paper)": replace(PAPER, n=1),
    "N=5 (paper)": PAPER,
    "N=5 shield": _SHIELD,
    "N=5 shield, shared cost": replace(_SHIELD, options={"cost": "shared"}),
    "N=5 shield, shared cost, route goal + turn": SAFE,
    "adaptive, shield, shared cost, route goal + turn": _ROUTE_TURN_ADAPTIVE,
    "N=1 shield, shared cost, route goal + turn": replace(SAFE, n=1),
    "adaptive, progress escape, shield, shared cost, route goal + turn": SAFE_ADAPTIVE,
}
"""The held-out table's rows."""

TABLES = ("validation", "validation_waypoints", "heldout", "traps")
"""The tables of :func:`run_beyond`, each written as ``beyond_<table>.csv``."""

REPORTED = beyond.BeyondSizes(name="reported", worlds=1, heldout_worlds=1)
"""The committed run: one training world and two held-out worlds per family (the bundled one
and a generated one), 8 expert demonstrations per world, full horizons."""


def run_beyond(quick: bool, progress: Callable[[str], None] = beyond.quiet) -> dict:
    """Every table of this part, as rows (plain dicts) and the RESULTS.md section."""
    sizes = beyond.QUICK if quick else REPORTED
    validation, waypoints = beyond.validation_tables(CANDIDATES, sizes, progress)
    heldout = beyond.heldout_table(HELDOUT_POLICIES, sizes, progress)
    verdicts = [beyond.trap_verdict(regime, sizes, learner=PAPER, progress=progress)
                for regime in beyond.REGIMES]
    section = beyond.markdown(validation, heldout, verdicts, sizes,
                              validation_waypoints=waypoints)
    return {"validation": validation, "validation_waypoints": waypoints, "heldout": heldout,
            "traps": [row for v in verdicts for row in v.rows], "markdown": section}


def write_beyond(tables: dict, out: Path) -> list[Path]:
    """``beyond_<table>.csv`` per table in ``out``, atomically."""
    written = []
    for name in TABLES:
        rows = tables[name]
        buffer = io.StringIO()
        if rows:
            writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
            writer.writeheader()
            writer.writerows(rows)
        written.append(write_atomic(out / f"beyond_{name}.csv", buffer.getvalue()))
    return written
