"""Stand-ins and files the app's tests share (imported by the test modules, not collected)."""

from __future__ import annotations

import types

PROBE_SCENARIO = "simple-dynamic"


def probe_model(data_dir):
    """A quick N=1 model of ``simple-dynamic`` (2 scripted demonstrations, 10 iterations, seed
    0) and the scenario, read through an app state on ``data_dir``: ``(scenario, model)``."""
    from learch.expert.demonstrator import Demonstrator
    from learch.learn.learner import Learch
    from learch_app.store import AppState

    scenario = AppState(data_dir).scenario(PROBE_SCENARIO)
    demos = [Demonstrator().demonstrate(scenario, seed=s) for s in range(2)]
    return scenario, Learch(n_steps=1, n_iter=10, random_state=0).fit(demos)


class StubTrainer:
    """Hands out fixed models; every demonstration is 'trained on' at once. Records the last
    correction goal given (``goal``) and the N asked about in :meth:`done` (``asked``)."""

    version = 0

    def __init__(self, models, demonstrations: int = 3):
        self.models = dict(models)
        self.demonstrations = demonstrations
        self.goal = None
        self.asked: list[int] = []

    def steps(self):
        return tuple(sorted(self.models))

    def snapshot(self, scenario, n):
        return self.models.get(n)

    def baseline(self, scenario):
        return None

    def status(self, scenario):
        return [types.SimpleNamespace(n=n, demonstrations=self.demonstrations)
                for n in self.steps()]

    def add(self, scenario, demos, goal=None):
        self.goal = goal
        return 1

    def forget(self, scenario, name):
        pass

    def done(self, scenario, n, ticket):
        self.asked.append(n)
        return True


def endless_demonstration(scenario, ticks: int) -> bytes:
    """A demonstration file of ``ticks`` stops that passes every check of the loader (the
    final state is the one its replay ends with), however far beyond the horizon."""
    import json

    from learch.core.world import initial_world, step
    from learch.demos import files as demos_io
    from learch.demos.record import Demonstration, now_iso

    demo = Demonstration(scenario, scenario.starts[0], ("stop",), created=now_iso())
    doc = demos_io.demonstration_to_dict(demo)
    world = initial_world(scenario, scenario.starts[0])
    for _ in range(ticks):
        world = step(world, "stop")
    doc.update(commands="S" * ticks, ticks=ticks, final={
        "robot": list(world.robot), "waypoint_index": world.waypoint_index,
        "collisions": world.collisions}, teacher_ticks=ticks,
        outcome="failure" if world.timed_out else "unfinished")
    return (json.dumps(doc) + "\n").encode("utf-8")
