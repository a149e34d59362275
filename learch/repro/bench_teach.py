"""Retraining fast enough to teach (``learch-nav bench``, section ``teach``; docs/design.md §8).

From hand-back to the retrained model, as the page's Correct waits for it (until the goal
holds; the trainer goes on with the rest of the correction's iterations after that): an N=5 model trained
on ``DEMOS`` stored expert demonstrations of ``complex`` (the smooth demonstrator, noise 0.1,
seeds 0, 1, ...), then ``CORRECTIONS`` corrections one after the other, each a take-over of
12 teacher commands (the scripted demonstrator standing in for the person) from a world the
model drove to. Each is timed from hand-back until the goal holds (the page's ``fix`` goal:
replayed from the start, the model keeps clear of the trouble it was heading for, and the
roll-back check from the training starts finds it no worse; the teacher's first command where
no trouble was ahead) or is given up, plus that last check, through the library's
:func:`learch.teach.corrections.retrain` with the trainer's settings: the trainer runs the same
batches on its thread and, in addition, saves and loads the model after each batch (timed
once per correction, ``publish_s``, and counted once per batch of ``goal_batch`` iterations). Targets: median at most 1 s, p95 at most 2 s.
"""

from __future__ import annotations

import statistics
import time
from typing import Callable

DEMOS = 50
CORRECTIONS = 12
TAKEOVER_TICKS = 12
TARGETS = (("handback_median_s", "hand-back to retrained model, median (s)", 1.0),
           ("handback_p95_s", "hand-back to retrained model, p95 (s)", 2.0))


def _quiet(message: str) -> None:
    pass


def percentile(values, q: float) -> float:
    """The ``q`` quantile of ``values`` (linear between closest ranks)."""
    ordered = sorted(values)
    position = (len(ordered) - 1) * q
    low = int(position)
    high = min(low + 1, len(ordered) - 1)
    return ordered[low] + (ordered[high] - ordered[low]) * (position - low)


def timed_check(scenario, seconds: list):
    """The roll-back check the page runs (:func:`learch.teach.corrections.validate_on` from the
    training starts, 100-tick episodes), its seconds appended to ``seconds``."""
    from learch.teach.corrections import validate_on

    def validate(model):
        began = time.perf_counter()
        score = validate_on(model, [scenario], 100).score()
        seconds.append(time.perf_counter() - began)
        return score
    return validate


def run_teach_bench(quick: bool = False, seed: int = 0,
                    progress: Callable[[str], None] = _quiet) -> dict:
    import tempfile
    from pathlib import Path

    from learch.core.scenario import load_scenario
    from learch.core.world import initial_world, step
    from learch.expert.demonstrator import Demonstrator
    from learch.learn.learner import Learch
    from learch.teach.corrections import CorrectionSettings, correction_goal, retrain
    from learch.teach.fix import trouble_ahead
    from learch.teach.loop import CREATED, correction_record, make_model
    from learch.teach.teacher import Teacher, TeacherSpec

    scenario = load_scenario("complex")
    demos_n, corrections_n = (5, 2) if quick else (DEMOS, CORRECTIONS)
    settings = CorrectionSettings(initial_iter=3) if quick else CorrectionSettings()
    expert = Demonstrator("smooth", noise=0.1)
    progress(f"teach: {demos_n} demonstrations of complex, an N=5 model")
    demos = [expert.demonstrate(scenario, seed=s, created=CREATED) for s in range(demos_n)]
    model = retrain(None, demos, settings, make=lambda: make_model("paper", 5, seed)).model
    teacher = Teacher(TeacherSpec("smooth", 0.0), seed)
    seconds, iterations, held, publish = [], [], [], []
    for i in range(corrections_n):
        start = scenario.starts[i % len(scenario.starts)]
        worlds = [initial_world(scenario, start)]
        tick = 4 + 3 * i
        while len(worlds) <= tick and not worlds[-1].done:
            worlds.append(step(worlds[-1], model.act(worlds[-1])))
        tick = min(tick, len(worlds) - 2)
        demo = correction_record(scenario, start, worlds, tick, "chosen", teacher,
                                 TAKEOVER_TICKS, model, 5)
        progress(f"teach: correction {i + 1} of {corrections_n}")
        trouble = trouble_ahead(model, worlds[:tick + 1])
        checks: list[float] = []
        done = retrain(model, [demo], settings, validate=timed_check(scenario, checks),
                       goal=correction_goal(demo, 5, None, trouble))
        model = done.model
        began = time.perf_counter()
        with tempfile.TemporaryDirectory() as folder:
            Learch.load(model.save(Path(folder) / "model.json"))
        publish.append(time.perf_counter() - began)
        # the trainer saves and loads the model after each batch of goal_batch iterations
        batches = -(-int(done.handback_iterations or done.iterations) // settings.goal_batch)
        # the page waits for the roll-back check after the goal (the retrain's last check)
        seconds.append(float(done.handback_seconds or done.seconds) + batches * publish[-1]
                       + (checks[-1] if checks else 0.0))
        iterations.append(done.iterations)
        held.append(bool(done.held))
    result = {"demonstrations": demos_n, "corrections": corrections_n,
              "instances": int(model.n_instances_),
              "handback_s": seconds, "iterations": iterations, "held": held,
              "publish_s": statistics.median(publish),
              "handback_median_s": statistics.median(seconds),
              "handback_p95_s": percentile(seconds, 0.95)}
    result["targets"] = [{"name": name, "what": what, "target": f"<= {bound:g}",
                          "measured": result[name],
                          "met": None if quick else bool(result[name] <= bound)}
                         for name, what, bound in TARGETS]
    return result


def format_teach(result: dict) -> list[str]:
    return [f"hand-back to retrained model (N=5, {result['demonstrations']} demonstrations, "
            f"{result['corrections']} corrections, {result['instances']} instances at the end): "
            f"median {result['handback_median_s']:.2f} s, p95 {result['handback_p95_s']:.2f} s, "
            f"iterations {statistics.median(result['iterations']):.0f} (median), goal held in "
            f"{sum(result['held'])} of {len(result['held'])}, one save+load "
            f"{result['publish_s']:.2f} s"]


__all__ = ["TARGETS", "format_teach", "percentile", "run_teach_bench"]
