"""Why corrections hurt, with numbers (issue 16, item 2; docs/design.md §8).

A ``corrections`` session of :mod:`learch.repro.teaching` (the paper's learner, the page's
correction handling) runs as usual; at each of its first ``corrections`` take-overs the model
before the correction is forked and the correction is also retrained in other ways from it
(``--variants``: ``w1``/``w100`` weight 1 or 100 instead of 25; ``norefine`` data-set
refinement off; ``stretch`` every teacher command of the stretch as the goal; ``fix`` the goal
``fix``, replayed from the start the model keeps clear of the trouble, without the roll-back;
``step1`` the step size 1 from the correction on, :func:`prepare`). One record per
correction and way (``teaching_diagnosis.csv``):

* ``held``, ``fixed``, ``regressed``: as in the loop (goal held; the trouble does not recur
  when replayed from the start; held-out success fell or collisions rose);
* ``old_before``/``old_after``: the share of the demonstrations' instances whose first command
  the model misses (without loss, each instance by its weight) before and after: a correction
  that contradicts them raises it;
* ``new_before``/``new_after``: the same over the correction's distinct instances;
* ``identical``: the correction's instances whose demonstrated sequence has a rival with another
  first command and the same sequence features (no cost can prefer the teacher's);
* ``instances``: the correction's instances; ``eta``: the step size of the next iteration.

``python -m learch.repro.teaching_diagnosis --family corridors --seed 0 --corrections 2
--variants w1 w100 norefine stretch --out DIR`` appends to ``DIR/teaching_diagnosis.csv``.
The scripted demonstrator stands in for the teacher.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
from pathlib import Path
from typing import Sequence

import numpy as np

COLUMNS = ("family", "seed", "correction", "variant", "held", "fixed", "regressed",
           "iterations", "old_before", "old_after", "new_before", "new_after", "identical",
           "instances", "eta")


def instance_stats(model, new: int) -> dict:
    """Mismatch shares over the old instances and the last ``new`` added, and the identical
    rivals among the new ones (module docstring)."""
    data = model._training
    _, _, without = data.evaluate()
    index = data.instance_index
    fresh = np.unique(index[-new:])
    old = np.setdiff1d(np.unique(index[:-new]), fresh)
    weights = data.weights
    identical = 0
    for i in fresh:
        state = data.instance_state[i]
        lo = data.starts[state]
        hi = data.starts[state + 1] if state + 1 < len(data.starts) else data.n_candidates
        rows = np.arange(lo, hi)
        features = data.sequence_features(rows)
        own = data.sequence_features(np.array([data.demo_row[i]]))[0]
        identical += bool((np.all(features == own, axis=1)
                           & (data.first[rows] != data.demo_first[i])).any())
    return {"old": float(weights[old][without[old]].sum() / max(1, weights[old].sum())),
            "new": float(without[fresh].mean()), "identical": identical}


def settings_of(variant: str, settings):
    if variant.startswith("w"):
        return dataclasses.replace(settings, weight=int(variant[1:]))
    if variant in ("stretch", "fix"):
        return dataclasses.replace(settings, goal=variant)
    return settings


def prepare(model, variant: str):
    """The forked model a variant retrains: ``norefine`` without data-set refinement,
    ``step1`` with the step size 1 at every iteration from the correction on (the
    ``constant`` schedule) instead of ``1/sqrt(t)``."""
    if variant == "norefine":
        model.refine = "never"
    elif variant == "step1":
        model.step_schedule, model.step_size = "constant", 1.0
    return model


def diagnose(family: str, seed: int, corrections: int, variants: Sequence[str]) -> list[dict]:
    from learch.learn.training_set import demonstration_instances
    from learch.repro import teaching
    from learch.teach import loop
    from learch.teach.corrections import CorrectionSettings, fork, retrain, train_batch
    from learch.teach.run import load_data

    job = teaching.family_job(family, teaching.REPORTED,
                              teaching.Variant("corrections", "corrections"))
    scenarios = [load_data(d) for d in job["scenarios"]]
    tests = [loop.TestSet(t["label"], load_data(t["scenario"]),
                          tuple(tuple(s) for s in t["starts"])) for t in job["tests"]]
    plain = dict(job["settings"])
    plain["corrections"] = CorrectionSettings(**plain["corrections"])
    settings = loop.TeachSettings(**plain)
    records: list[dict] = []

    def record(n, variant, done, demo, before_eval, before_stats, weight, model):
        after = loop.evaluate_tests(done.model, tests, settings.max_ticks)
        k = len(demonstration_instances(demo, settings.steps))
        stats = instance_stats(done.model, k * weight)
        records.append({
            "family": family, "seed": seed, "correction": n, "variant": variant,
            "held": done.held, "fixed": loop.fixed(done.model, demo, settings.max_ticks,
                                                   settings.stall_ticks),
            "regressed": after["success_rate"] < before_eval["success_rate"]
            or after["collisions"] > before_eval["collisions"],
            "iterations": done.iterations, "old_before": before_stats["old"],
            "old_after": stats["old"], "new_before": before_stats["new"],
            "new_after": stats["new"], "identical": stats["identical"], "instances": k,
            "eta": 1 / np.sqrt(len(model.state_.history) + 1)})

    class Session(loop._Session):
        def _retrain(self, demos, goal):
            if goal is None or len(self.corrections) >= corrections:
                return super()._retrain(demos, goal)
            demo, n = demos[0], len(self.corrections)
            before = fork(self.model)
            weight = self.s.corrections.weight
            probe = train_batch(fork(before), [demo], 0, weight)
            k = len(demonstration_instances(demo, self.s.steps))
            before_stats = instance_stats(probe, k * weight)
            before_eval = loop.evaluate_tests(before, self.tests, self.s.max_ticks)
            done = super()._retrain(demos, goal)
            record(n, "page", done, demo, before_eval, before_stats, weight, before)
            for variant in variants:
                model = prepare(fork(before), variant)
                chosen = settings_of(variant, self.s.corrections)
                other = retrain(model, demos, chosen, goal=goal)
                probe = train_batch(fork(before), [demo], 0, chosen.weight)
                record(n, variant, other, demo, before_eval,
                       instance_stats(probe, k * chosen.weight), chosen.weight, before)
            return done

    Session(scenarios, tests, loop.Teacher(teaching.TEACHER, seed), "corrections", "paper",
            seed, settings, lambda ticks: None).run()
    return records


def csv_text(records: Sequence[dict], header: bool = True) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(COLUMNS), lineterminator="\n")
    if header:
        writer.writeheader()
    for r in records:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buffer.getvalue()


def read_csv(path: Path) -> list[dict]:
    if not Path(path).is_file():
        return []
    with open(path, encoding="utf-8", newline="") as handle:
        return list(csv.DictReader(handle))


def main(argv: Sequence[str] | None = None) -> int:
    from learch.core.fileio import write_atomic

    parser = argparse.ArgumentParser(prog="python -m learch.repro.teaching_diagnosis")
    parser.add_argument("--family", required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--corrections", type=int, default=2)
    parser.add_argument("--variants", nargs="*", default=["w1", "w100", "norefine", "stretch"])
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    records = diagnose(args.family, args.seed, args.corrections, args.variants)
    path = args.out / "teaching_diagnosis.csv"
    kept = read_csv(path)
    print(write_atomic(path, csv_text(kept + records)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())


__all__ = ["COLUMNS", "csv_text", "diagnose", "instance_stats", "read_csv"]
