"""The "Beyond the paper" part of ``learch-nav reproduce`` (DESIGN §7): which options, and how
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
from typing import Any, Callable

from learch.core.fileio import write_atomic
from learch.repro import beyond

ROUTE_TURN = "window+control+goal-route+turn"
"""The feature set with the route-aware goal sign and the turn group (DESIGN §7)."""

PROGRESS = "adaptive N (1/5, progress escape, patience 2), shield, shared cost, route goal + turn"
"""The adaptive policy whose stalls end in a committed plan that progresses
(:class:`learch.learn.adaptive.AdaptivePolicy`, ``escape="progress"``; patience chosen on
validation waypoints and starts of the training worlds)."""

CANDIDATES: dict[str, dict[str, Any]] = {
    "paper (indexed cost, geodesic goal, no shield)": {"n_steps": 5, "safety": "off"},
    "+ shield": {"n_steps": 5, "safety": "shield"},
    "+ shield, shared cost": {"n_steps": 5, "safety": "shield", "cost": "shared"},
    "+ shield, shared cost, route goal + turn": {"n_steps": 5, "safety": "shield",
                                                 "cost": "shared", "feature_set": ROUTE_TURN},
    "+ shield, shared cost, route goal + turn + collision": {
        "n_steps": 5, "safety": "shield", "cost": "shared", "feature_set": ROUTE_TURN + "+collision"},
    "+ shield, shared cost, route goal + turn, collision-free training": {
        "n_steps": 5, "safety": "shield", "cost": "shared", "feature_set": ROUTE_TURN,
        "train_safety": "filter"},
    "adaptive N (1/5, patience 8), shield, shared cost, route goal + turn": {
        "policy": "adaptive", "steps": [1, 5], "safety": "shield", "cost": "shared",
        "feature_set": ROUTE_TURN},
    "adaptive N (1/5, progress escape, patience 8), shield, shared cost, route goal + turn": {
        "policy": "adaptive", "steps": [1, 5], "rule": {"escape": "progress", "patience": 8},
        "safety": "shield", "cost": "shared", "feature_set": ROUTE_TURN},
    PROGRESS: {
        "policy": "adaptive", "steps": [1, 5], "rule": {"escape": "progress", "patience": 2},
        "safety": "shield", "cost": "shared", "feature_set": ROUTE_TURN},
}
"""Options compared on validation starts (all at N=5 unless adaptive)."""

HELDOUT_POLICIES: dict[str, dict[str, Any]] = {
    "N=1 (paper)": {"n_steps": 1, "safety": "off"},
    "N=5 (paper)": {"n_steps": 5, "safety": "off"},
    "N=5 shield": {"n_steps": 5, "safety": "shield"},
    "N=5 shield, shared cost": {"n_steps": 5, "safety": "shield", "cost": "shared"},
    "N=5 shield, shared cost, route goal + turn": CANDIDATES[
        "+ shield, shared cost, route goal + turn"],
    "adaptive, shield, shared cost, route goal + turn": CANDIDATES[
        "adaptive N (1/5, patience 8), shield, shared cost, route goal + turn"],
    "N=1 shield, shared cost, route goal + turn": {
        **CANDIDATES["+ shield, shared cost, route goal + turn"], "n_steps": 1},
    "adaptive, progress escape, shield, shared cost, route goal + turn": CANDIDATES[PROGRESS],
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
    verdicts = [beyond.trap_verdict(regime, sizes, learner={"safety": "off"}, progress=progress)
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
