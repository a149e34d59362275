"""Big open worlds, and ``learch-nav bench --scale``: how the demonstrator and the learner
scale with the side of the world (DESIGN §3-4).

:func:`scale_world` draws an open ``S x S`` map (no static obstacles) from a seed with
``S // 2`` moving agents, alternately

* a *pacer*: a scripted agent walking out and back (looping) over a straight run of 3 to
  ``S // 3`` cells, the runs of different pacers disjoint (as in :mod:`learch.repro.families`);
* an ``ahead`` agent (not yielding, with ``respawn``): it crosses the map along its row or
  column, one cell every ``period`` (1 or 2) ticks, and re-enters at the far side.

No agent depends on the robot, so the demonstrator plans over space-time
(:mod:`learch.expert.tables`). Three robot starts near one corner, three waypoints at least
``S / 2`` apart (Manhattan), horizon ``8 S``. The same ``(size, seed)`` gives the same YAML
text.

:func:`run_scale` (``learch-nav bench --scale``) measures, at S = 25, 50 and 100 (world seed 0):

* the demonstrator (``smooth``): seconds per demonstration, *cold* (a fresh
  :class:`~learch.expert.Demonstrator` per demonstration, so its tables are built inside the
  time), one demonstration from each start, at noise 0 and at noise 0.1; the median;
* the learner (N = 5) on those noise-0.1 demonstrations: ``act()`` median ms over the
  demonstrations' worlds, the median of a few training iterations after the caches are built
  (the build is timed separately), and the number of instances.

Each measurement runs in its own subprocess (:func:`child_main`) and reports that process's
peak resident memory (``ru_maxrss``), so one measurement's peak does not hide in another's;
``baseline_rss_mb`` is the peak of a subprocess that only imports the library. The learner's
subprocess gets the demonstrations' commands, not the demonstrator.
"""

from __future__ import annotations

import json
import resource
import statistics
import subprocess
import sys
import time
from typing import Callable

import numpy as np

from learch.core.scenario import Scenario, parse_scenario

HORIZON_PER_CELL = 8
"""The horizon is this many ticks per cell of the side."""
DIRECTIONS = ("up", "left", "right", "down")


def scale_world(size: int, seed: int = 0) -> str:
    """Scenario YAML of the open ``size x size`` world ``seed`` (see the module docstring)."""
    if size < 8:
        raise ValueError(f"size must be at least 8, got {size}")
    rng = np.random.default_rng([size, seed, 25])
    starts = [(1, 1), (2, 1), (1, 2)]
    taken: set[tuple[int, int]] = set(starts)
    agents: list[str] = []
    for i in range(size // 2):
        if i % 2 == 0:
            agents.append(_pacer(size, rng, taken))
        else:
            agents.append(_ahead(size, rng, taken))
    waypoints: list[tuple[int, int]] = []
    while len(waypoints) < 3:
        cell = (int(rng.integers(0, size)), int(rng.integers(0, size)))
        previous = waypoints[-1] if waypoints else starts[0]
        if cell not in taken and abs(cell[0] - previous[0]) + abs(cell[1] - previous[1]) >= size // 2:
            waypoints.append(cell)
    lines = [f"name: open-{size}-{seed}",
             f'description: "Open {size}x{size} world, {len(agents)} agents (seed {seed})."',
             "map: |"]
    lines += ["  " + "." * size for _ in range(size)]
    lines.append("starts: [" + ", ".join(f"[{x}, {y}]" for x, y in starts) + "]")
    lines.append("waypoints: [" + ", ".join(f"[{x}, {y}]" for x, y in waypoints) + "]")
    lines.append(f"horizon: {HORIZON_PER_CELL * size}")
    lines.append("agents:")
    lines += agents
    return "\n".join(lines) + "\n"


def load_scale_world(size: int, seed: int = 0) -> Scenario:
    """:func:`scale_world` parsed."""
    return parse_scenario(scale_world(size, seed), source=f"open-{size}-{seed}")


def _pacer(size: int, rng: np.random.Generator, taken: set) -> str:
    """A looping out-and-back script over a fresh straight run."""
    while True:
        length = int(rng.integers(3, max(4, size // 3 + 1)))
        horizontal = bool(rng.integers(0, 2))
        x, y = int(rng.integers(0, size)), int(rng.integers(0, size))
        cells = [(x + i, y) if horizontal else (x, y + i) for i in range(length)]
        if all(0 <= cx < size and 0 <= cy < size and (cx, cy) not in taken for cx, cy in cells):
            break
    taken.update(cells)
    there, back = ("R", "L") if horizontal else ("U", "D")
    k = length - 1
    phase = int(rng.integers(0, 2 * k))
    start = cells[phase] if phase <= k else cells[2 * k - phase]
    moves = (there * k + back * k)[phase:] + (there * k + back * k)[:phase]
    return (f"  - start: [{start[0]}, {start[1]}]\n"
            f"    motion: {{type: script, moves: {moves}, loop: true}}")


def _ahead(size: int, rng: np.random.Generator, taken: set) -> str:
    """A non-yielding ``ahead`` agent that respawns, on a fresh start cell."""
    while True:
        cell = (int(rng.integers(0, size)), int(rng.integers(0, size)))
        if cell not in taken:
            break
    taken.add(cell)
    direction = DIRECTIONS[int(rng.integers(0, 4))]
    period = int(rng.integers(1, 3))
    phase = int(rng.integers(0, period))
    return (f"  - start: [{cell[0]}, {cell[1]}]\n"
            f"    motion: {{type: ahead, direction: {direction}, period: {period}, "
            f"phase: {phase}, respawn: true}}")


# --------------------------------------------------------------------------------------------
# learch-nav bench --scale

SIZES = (25, 50, 100)
QUICK_SIZES = (10, 12, 14)
"""A quick run's sides (the keys stay ``"25"``, ``"50"``, ``"100"``; ``side`` says the real one)."""
STYLE = "smooth"
NOISES = (0.0, 0.1)
LEARNER_NOISE = 0.1
SETTINGS = {"act_calls": 100, "act_model_iterations": 10, "timed_iterations": 3}
QUICK_SETTINGS = {"act_calls": 10, "act_model_iterations": 2, "timed_iterations": 1}


def _quiet(message: str) -> None:
    pass


def run_scale(quick: bool = False, seed: int = 0,
              progress: Callable[[str], None] = _quiet) -> dict:
    """Every scale measurement once (see the module docstring); the JSON-ready result."""
    began = time.perf_counter()
    settings = QUICK_SETTINGS if quick else SETTINGS
    sides = QUICK_SIZES if quick else SIZES
    result: dict = {
        "quick": quick, "style": STYLE,
        "memory": "peak RSS of one subprocess per measurement (ru_maxrss)",
        "baseline_rss_mb": {kind: in_subprocess({"task": "idle", "imports": kind})["peak_rss_mb"]
                            for kind in ("demonstrator", "learner")},
        "demonstrator": {}, "learner": {},
    }
    for label, side in zip(SIZES, sides):
        entry: dict = {"side": side}
        for noise in NOISES:
            progress(f"scale {side}: demonstrations at noise {noise:g}")
            run = in_subprocess({"task": "demonstrate", "side": side, "noise": noise})
            entry[f"noise_{noise:g}"] = {key: run[key] for key in (
                "seconds", "cpu_seconds", "seconds_each", "ticks_each", "peak_rss_mb")}
            if noise == LEARNER_NOISE:
                demos = run["demonstrations"]
        result["demonstrator"][str(label)] = entry
        progress(f"scale {side}: learner (N=5)")
        learner = in_subprocess({"task": "learn", "side": side, "demonstrations": demos,
                                 "seed": seed, **settings})
        result["learner"][str(label)] = {"side": side, **learner}
    result["seconds"] = time.perf_counter() - began
    return result


def in_subprocess(task: dict) -> dict:
    """Run one measurement in a fresh Python process (:func:`child_main`); its JSON result."""
    completed = subprocess.run(
        [sys.executable, "-c", "from learch.repro.scale import child_main; child_main()"],
        input=json.dumps(task), capture_output=True, text=True, check=False)
    if completed.returncode != 0:
        tail = completed.stderr.strip().splitlines()[-1:] or ["no message"]
        raise RuntimeError(f"bench subprocess {task['task']!r} failed: {tail[0]}")
    return json.loads(completed.stdout)


def child_main() -> None:
    """A measurement subprocess: a task as JSON on stdin, its result as JSON on stdout."""
    task = json.loads(sys.stdin.read())
    result = _TASKS[task["task"]](task)
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / (
        1024 * 1024 if sys.platform == "darwin" else 1024)
    json.dump(result, sys.stdout)


def _idle(task: dict) -> dict:
    """Only the imports of a demonstrator or a learner measurement (the memory baseline)."""
    import learch.expert.demonstrator  # noqa: F401
    import learch.repro.scale  # noqa: F401

    if task["imports"] == "learner":
        import learch.demos.files  # noqa: F401
        import learch.learn.learner  # noqa: F401
    return {}


def _demonstrate(task: dict) -> dict:
    """One cold demonstration from each start (a fresh demonstrator each time)."""
    from learch.expert import Demonstrator

    scenario = load_scale_world(task["side"])
    seconds, cpu, ticks, demos = [], [], [], []
    for i, start in enumerate(scenario.starts):
        expert = Demonstrator(STYLE, noise=task["noise"])
        began, began_cpu = time.perf_counter(), time.process_time()
        demo = expert.demonstrate(scenario, start=start, seed=i, created="1970-01-01T00:00:00+00:00")
        seconds.append(time.perf_counter() - began)
        cpu.append(time.process_time() - began_cpu)
        ticks.append(len(demo.commands))
        demos.append({"start": list(start), "seed": i, "commands": "".join(
            c[0].upper() for c in demo.commands)})
    return {"seconds": statistics.median(seconds), "cpu_seconds": statistics.median(cpu),
            "seconds_each": seconds, "ticks_each": ticks, "demonstrations": demos}


def _learn(task: dict) -> dict:
    """N = 5 on the given demonstrations: act() latency, iteration seconds, instances."""
    from learch.core.world import LETTERS
    from learch.demos.files import Demonstration
    from learch.learn.learner import Learch

    scenario = load_scale_world(task["side"])
    demos = [Demonstration(scenario=scenario, start=tuple(d["start"]),
                           commands=tuple(LETTERS[c] for c in d["commands"]),
                           source=f"expert:{STYLE}", seed=d["seed"],
                           created="1970-01-01T00:00:00+00:00")
             for d in task["demonstrations"]]
    model = Learch(n_steps=5, random_state=task["seed"])
    began = time.perf_counter()
    model.partial_fit(demos, n_iter=0)
    build = time.perf_counter() - began
    model.partial_fit([], n_iter=task["act_model_iterations"])
    iterations = [r.seconds for r in model.history_[:task["timed_iterations"]]]
    worlds = [w for d in demos for w in d.worlds()[:-1]]
    times = []
    for i in range(task["act_calls"]):
        world = worlds[(i * 7919) % len(worlds)]
        began = time.perf_counter()
        model.act(world)
        times.append(time.perf_counter() - began)
    return {"instances": model.n_instances_, "cache_build_s": build,
            "train_iteration_s": statistics.median(iterations),
            "act_ms": 1000.0 * statistics.median(times), "act_calls": task["act_calls"]}


_TASKS = {"idle": _idle, "demonstrate": _demonstrate, "learn": _learn}


def format_scale(result: dict) -> str:
    """The scale result as readable text."""
    lines = ["learch-nav bench --scale: open S x S worlds, S/2 agents"
             + (" (quick smoke run: small sides)" if result["quick"] else "")
             + f", {result['seconds']:.0f} s",
             f"memory: {result['memory']}; a subprocess that only imports peaks at "
             f"{result['baseline_rss_mb']['demonstrator']:.0f} MB (demonstrator), "
             f"{result['baseline_rss_mb']['learner']:.0f} MB (learner)",
             "",
             f"demonstrator ({result['style']}, cold), median per demonstration: "
             "wall s / CPU s (peak MB)",
             f"{'S':>5}  {'noise 0':>22}  {'noise 0.1':>22}"]
    for entry in result["demonstrator"].values():
        cells = []
        for noise in NOISES:
            run = entry[f"noise_{noise:g}"]
            cells.append(f"{run['seconds']:.3f} / {run['cpu_seconds']:.3f} "
                         f"({run['peak_rss_mb']:.0f})")
        lines.append(f"{entry['side']:>5}  " + "  ".join(f"{c:>22}" for c in cells))
    lines += ["", "learner, N=5 on the noise-0.1 demonstrations",
              f"{'S':>5}  {'instances':>9}  {'act() ms':>9}  {'iteration s':>11}  "
              f"{'cache build s':>13}  {'peak MB':>7}"]
    for entry in result["learner"].values():
        lines.append(f"{entry['side']:>5}  {entry['instances']:>9}  {entry['act_ms']:>9.2f}  "
                     f"{entry['train_iteration_s']:>11.3f}  {entry['cache_build_s']:>13.2f}  "
                     f"{entry['peak_rss_mb']:>7.0f}")
    return "\n".join(lines)
