"""Why corrections hurt, and which correction handling to keep: the ``corrections`` protocol
on *training* worlds, tested on their validation starts and validation waypoints only
(docs/design.md §8: held-out tests never choose). One variant per run, written as JSON::

    python scripts/teach_mechanism.py FAMILY VARIANT OUT.json [ROUNDS]

Variants (``learch.teach.corrections.CorrectionSettings``): ``page`` (weight 25, goal on the
first command: the page's handling before this change), ``light`` (weight 5), ``stretch``
(the goal on every corrected command), ``rollback`` (roll a correction back when the training
starts do worse).
"""

import dataclasses
import json
import sys
import time

from learch.repro.beyond import VALIDATION_SEED, validation_variants
from learch.repro.beyond_worlds import training_worlds, validation_starts
from learch.teach.corrections import CorrectionSettings
from learch.teach.loop import TeachSettings, TestSet, rates, run_session
from learch.teach.teacher import TeacherSpec

VARIANTS = {
    "page": CorrectionSettings(),
    "light": CorrectionSettings(weight=5),
    "stretch": CorrectionSettings(goal="stretch"),
    "rollback": CorrectionSettings(rollback=True),
    "stretch-rollback": CorrectionSettings(goal="stretch", rollback=True),
}


def main(family: str, variant: str, out: str, rounds: int = 6, learner: str = "paper") -> None:
    (world,) = training_worlds(1, (family,))
    tests = [TestSet("validation starts", world.scenario,
                     tuple(validation_starts(world.scenario, 3, VALIDATION_SEED)))]
    tests += [TestSet("validation waypoints", v, tuple(v.starts[:3]))
              for v in validation_variants(world, 1)]
    settings = TeachSettings(budget=400, max_ticks=150, max_rounds=rounds,
                             corrections=VARIANTS[variant])
    began = time.perf_counter()
    result = run_session([world.scenario], tests, TeacherSpec("smooth", 0.1), "corrections",
                         learner, 0, settings)
    doc = {"family": family, "world": world.name, "variant": variant, "learner": learner,
           "settings": dataclasses.asdict(VARIANTS[variant]), "rows": result.rows,
           "corrections": result.corrections, "rates": rates(result.corrections),
           "seconds": time.perf_counter() - began}
    with open(out, "w", encoding="utf-8") as handle:
        json.dump(doc, handle, indent=1)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], *(int(a) for a in sys.argv[4:5]))
