"""One learner measurement of ``learch-nav bench``, run against an implementation of the
library in its own process (docs/design.md §3, last paragraph).

:mod:`learch.repro.bench` runs this file's source with ``python -c`` and ``PYTHONPATH`` set to
a tree of the library: this package's own, or the previous implementation's
(:mod:`learch.repro.reference`). So the same measuring code, on the same demonstrations, times
both in the same run, and each figure is printed beside its reference as a ratio. The probe
imports only what both implementations have (the scenario loader, ``World``'s command letters,
``Demonstration``, ``Learch`` and ``demonstration_instances``), never this package's bench.

A task arrives as JSON on stdin, its result leaves as JSON on stdout:

* ``train``: ``Learch(n_steps, cost, random_state=seed)`` on the given demonstrations: the
  cache build (``partial_fit(demos, n_iter=0)``) timed apart, then ``timed_iterations``
  iterations, their seconds (the learner's own records) and CPU seconds; the peak resident
  memory (``VmHWM``) after the imports and at the end, and per instance; ``act()``'s
  commands on the ``check`` demonstrations' worlds.
* ``act``: models trained for ``iterations`` iterations (step-indexed, and step-shared), then
  ``act()`` median ms over ``calls`` calls on the demonstrations' worlds (cycled): the indexed
  model with the shield off and on, the shared one with the shield; and their commands.
"""

from __future__ import annotations

import json
import resource
import statistics
import sys
import time


def _peak_mb() -> float:
    """Peak resident memory: ``VmHWM`` where Linux gives it (its ``ru_maxrss`` survives
    ``exec``, so a subprocess would report its parent's peak), else ``ru_maxrss``."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024) if sys.platform == "darwin" else peak / 1024


def _demos(scenario, entries: list) -> list:
    from learch.core.world import LETTERS
    from learch.demos.files import Demonstration

    return [Demonstration(scenario=scenario, start=tuple(d["start"]),
                          commands=tuple(LETTERS[c] for c in d["commands"]),
                          source="expert:smooth", seed=d["seed"],
                          created="1970-01-01T00:00:00+00:00")
            for d in entries]


def _worlds(demos: list) -> list:
    return [w for d in demos for w in d.worlds()[:-1]]


def _train(task: dict) -> dict:
    from learch.core.scenario import load_scenario
    from learch.learn.learner import Learch

    scenario = load_scenario(task["scenario"])
    demos = _demos(scenario, task["demonstrations"])
    check = _worlds(_demos(scenario, task["check"]))
    imports_mb = _peak_mb()
    model = Learch(n_steps=task["n_steps"], cost=task["cost"], random_state=task["seed"],
                   safety="off")
    began, began_cpu = time.perf_counter(), time.process_time()
    model.partial_fit(demos, n_iter=0)
    build, build_cpu = time.perf_counter() - began, time.process_time() - began_cpu
    del demos
    cpu = []
    for _ in range(task["timed_iterations"]):
        began_cpu = time.process_time()
        model.partial_fit([], n_iter=1)
        cpu.append(time.process_time() - began_cpu)
    peak = _peak_mb()
    return {"instances": model.n_instances_, "cache_build_s": build,
            "cache_build_cpu_s": build_cpu,
            "iterations_s": [r.seconds for r in model.history_],
            "train_iteration_s": statistics.median(r.seconds for r in model.history_),
            "train_iteration_cpu_s": statistics.median(cpu),
            "imports_rss_mb": imports_mb, "peak_rss_mb": peak,
            "kb_per_instance": 1024.0 * (peak - imports_mb) / model.n_instances_,
            "commands": [model.act(w) for w in check]}


def _median_ms(function, worlds: list, calls: int) -> tuple[float, list]:
    """Median ms of ``function`` over ``calls`` calls on ``worlds`` (cycled), and its answers.
    The same measure as :func:`learch.repro.bench._median_ms`, written here again on purpose:
    the probe runs against the previous implementation's tree too, which has no such helper."""
    times, answers = [], []
    for i in range(calls):
        world = worlds[i % len(worlds)]
        began = time.perf_counter()
        answers.append(function(world))
        times.append(time.perf_counter() - began)
    return 1000.0 * statistics.median(times), answers


def _act(task: dict) -> dict:
    from learch.core.scenario import load_scenario
    from learch.learn.learner import Learch

    scenario = load_scenario(task["scenario"])
    demos = _demos(scenario, task["demonstrations"])
    worlds = _worlds(demos)
    result: dict = {"ms": {}, "commands": {}}
    for cost in ("indexed", "shared"):
        model = Learch(n_steps=task["n_steps"], cost=cost, random_state=task["seed"],
                       safety="off")
        model.partial_fit(demos, n_iter=task["iterations"])
        for safety in ("off", "shield") if cost == "indexed" else ("shield",):
            name = safety if cost == "indexed" else "shared"
            model.act(worlds[0], safety=safety)  # warm: featurizer and caches
            result["ms"][name], result["commands"][name] = _median_ms(
                lambda w: model.act(w, safety=safety), worlds, task["calls"])
    return result


_TASKS = {"train": _train, "act": _act}


def main() -> None:
    task = json.loads(sys.stdin.read())
    import learch

    result = _TASKS[task["task"]](task)
    result["library"] = learch.__file__
    json.dump(result, sys.stdout)


if __name__ == "__main__":
    main()
