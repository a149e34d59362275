"""The paper's experiments, all at once: :func:`run_all` (paper sections 3.3, 3.4, 4.2).

Every experiment is deterministic: the scripted demonstrator (docs/design.md §4) stands in for the
paper's human subject, and every seed is fixed (:mod:`learch.repro.settings`). :func:`run_all`
runs them all at one of two sizes (:data:`QUICK`, :data:`FULL`) and returns plain records
(:mod:`learch.repro.records`); :func:`claims` turns them into one verdict per paper claim. The
``reproduce`` command writes a CSV and a PNG per figure and ``RESULTS.md``
(:mod:`learch.repro.outputs`, :mod:`learch.repro.report`).

The experiments, one module per group of figures: :mod:`learch.repro.simple_worlds` (Figs.
1-3), :mod:`learch.repro.gateways` (Figs. 4-5), :mod:`learch.repro.complex_world` (Figs. 7,
10), :mod:`learch.repro.behaviour` (Figs. 8, 11). :func:`run_all` runs them as independent
units of work (:mod:`learch.repro.units`), serially, in local processes or on a Dask cluster
(:mod:`learch.parallel`), with the same numbers bit for bit.

Which data trains which test (paper 4.2: "for each testing scenario, either with different
waypoints or moving agents"): the multi-step models are trained on demonstrations of
``complex`` from its listed starts plus a seeded sample of further free cells, and are tested
on *other* free cells of ``complex`` (held-out starts), on ``complex-heldout-waypoints`` and
``complex-heldout-agents``, and on ``smooth-turn`` and ``trap``, none of which any training
demonstration visits. Hyper-parameters are the learner's defaults except the iteration counts
of :class:`Sizes`, which were fixed before any test scenario was run (the training curves
flatten by then); nothing is tuned on a test scenario.
"""

from __future__ import annotations

import time

from learch.parallel import Runner
from learch.repro.behaviour import held_out_behaviour
from learch.repro.claims import VERDICTS, Claim, claims
from learch.repro.complex_world import complex_training, figs7_10_training, select_features
from learch.repro.gateways import figs4_5_gateways
from learch.repro.records import Results
from learch.repro.settings import FULL, QUICK, Progress, Sizes, quiet
from learch.repro.simple_worlds import figs2_3_settings, fig1_refinement_need
from learch.repro.training import split_complex_starts
from learch.repro.units import assemble, first_keys, job_data, next_keys, run_unit, unit_label


def run_all(sizes: Sizes, progress: Progress = quiet, *, jobs: int | None = None,
            cluster: str | None = None) -> Results:
    """Every experiment at ``sizes``; deterministic.

    The units of work (:mod:`learch.repro.units`) run in this process, in ``jobs`` local
    processes or on the Dask ``cluster`` (an address or ``local:K``, :mod:`learch.parallel`),
    with the same results: they are assembled in a fixed order, never the order they finish
    in. The units that need the chosen goal feature set start once the selection's are done.
    ``progress`` receives each unit's label as it finishes.
    """
    began = time.perf_counter()
    job = job_data(sizes)

    def done(key) -> None:
        progress(f"finished {unit_label(key)}")

    with Runner(jobs=jobs, cluster=cluster) as runner:
        results = runner.run(run_unit, job, first_keys(sizes), done=done,
                             then=lambda key, so_far: next_keys(sizes, key, so_far))
    return assemble(sizes, results, seconds=time.perf_counter() - began)


__all__ = [
    "Claim", "FULL", "QUICK", "Results", "Sizes", "VERDICTS", "claims", "complex_training",
    "fig1_refinement_need", "figs2_3_settings", "figs4_5_gateways", "figs7_10_training",
    "held_out_behaviour", "run_all", "select_features", "split_complex_starts",
]
