"""One cell of a sweep: demonstrate, train, evaluate (docs/design.md §3-§5), as a pure function.

:func:`run_cell` takes the spec's plain data (:meth:`learch.sweep.spec.SweepSpec.to_data`) and
a cell key ``(seed, option-set name, N)`` and returns plain rows: strings, integers and floats.
It first checks that the versions of learch-nav, numpy and scikit-learn here are those the
sweep started with, rebuilds the scenarios (by bundled name or from a file's text), makes the
demonstrations with the scripted :class:`learch.Demonstrator` from seeds, trains
:class:`learch.Learch` (the LEARCH spec of :mod:`learch.policies` for the cell's N and option
set, its ``safety`` acting as the spec's) and evaluates it with :func:`learch.evaluate`. Nothing depends on the
process, the machine or the order cells run in, so a serial run, local processes and a Dask
cluster give the same numbers bit for bit.

Seeds of a cell with seed ``s``:

* demonstration ``i`` of training scenario ``t`` starts at ``starts[(s + i) % len(starts)]``
  and its expert's noise draws from ``numpy.random.SeedSequence((s, t, i))``;
* the learner's ``random_state`` is ``s``;
* evaluation on each test scenario starts from its starts cycled from ``s``
  (:func:`learch.evaluate`'s ``seed``).
"""

from __future__ import annotations

import numpy as np

from learch import Demonstrator, evaluate
from learch.evaluation.episodes import REPORTED
from learch.policies import PolicyKind, PolicySpec, build
from learch.sweep.spec import DATA_FORMAT, ScenarioRef, check_environment

METRICS = tuple(metric.name for metric in REPORTED)
"""Per-episode means of :class:`learch.evaluation.Summary` reported per row, in column order
(:data:`learch.evaluation.episodes.REPORTED`, the evaluation's one list)."""

KEY_COLUMNS = ("seed", "options", "N", "test", "episodes")
"""The columns that say which run a row is; the canonical row order sorts by the first four."""

COLUMNS = KEY_COLUMNS + METRICS
"""Every column of results.csv, in order."""

DEMO_CREATED = "1970-01-01T00:00:00+00:00"
"""The creation time stamped on a sweep's demonstrations (they are never saved; a fixed value
keeps a cell a function of its arguments)."""


def demo_seed(seed: int, train_index: int, demo_index: int) -> int:
    """The expert's seed for one demonstration of a cell (see the module docstring)."""
    return int(np.random.SeedSequence((seed, train_index, demo_index)).generate_state(1)[0])


def demonstrations(job: dict, seed: int) -> list:
    """The cell's training demonstrations: ``demos`` per training scenario, in spec order."""
    expert = Demonstrator(job["expert"]["style"], job["expert"]["noise"])
    demos = []
    for t, ref in enumerate(job["train"]):
        scenario = ScenarioRef.from_data(ref).load()
        starts = scenario.starts
        for i in range(job["demos"]):
            start = tuple(starts[(seed + i) % len(starts)])
            demos.append(expert.demonstrate(scenario, start=start, seed=demo_seed(seed, t, i),
                                            created=DEMO_CREATED))
    return demos


def run_cell(job: dict, cell) -> list[dict]:
    """Rows of one cell, one per test scenario in spec order (see the module docstring)."""
    if job.get("format") != DATA_FORMAT:
        raise ValueError(f"sweep data of format {job.get('format')!r}, expected {DATA_FORMAT} "
                         "(install the same learch-nav on every worker)")
    check_environment(job["environment"])
    seed, name, n = int(cell[0]), str(cell[1]), int(cell[2])
    options = dict(job["options"][name])
    safety = options.pop("safety", None)
    spec = PolicySpec(PolicyKind.LEARCH, n=n, safety=safety,
                      options={**options, "random_state": seed})
    model = build(spec, demos=demonstrations(job, seed))
    rows = []
    for ref in job["test"]:
        scenario = ScenarioRef.from_data(ref).load()
        summary = evaluate(model, scenario, episodes=job["episodes"], seed=seed)
        row = {"seed": seed, "options": name, "N": n, "test": ref["label"],
               "episodes": int(summary.n_episodes)}
        row.update({metric: float(getattr(summary, metric)) for metric in METRICS})
        rows.append(row)
    return rows

