"""Big open worlds, and ``learch-nav bench --scale``: how the demonstrator and the learner
scale with the side of the world (docs/design.md §3-4).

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

:func:`run_scale` (``learch-nav bench --scale``) measures (world seed 0):

* the demonstrator (``smooth``) on the worlds of :data:`CASES` (S = 25 to 200 with S/2
  agents, then 25 to 100 agents at S = 100 and 200 agents at S = 200): seconds per demonstration, *cold* (a fresh
  :class:`~learch.expert.Demonstrator` per demonstration, so its tables are built inside the
  time), one demonstration from each start, at noise 0 and at noise 0.1; the median; beside
  it, in the same run, the previous demonstrator (:data:`REFERENCE`, the space-time table on
  every world), the ratio of the two and whether their demonstrations are the same;
* the learner (N = 5) on the noise-0.1 demonstrations of S = 25, 50 and 100: ``act()``
  median ms over the demonstrations' worlds, the median of a few training iterations after
  the caches are built (the build is timed separately), and the number of instances.

Each measurement runs in its own subprocess (:func:`child_main`) and reports that process's
peak resident memory (:func:`peak_rss_mb`), so one measurement's peak does not hide in
another's; ``baseline_rss_mb`` is the peak of a subprocess that only imports the library. The
learner's subprocess gets the demonstrations' commands, not the demonstrator.
"""

from __future__ import annotations

import importlib.util
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from learch.core.limits import MAX_AGENTS, MAX_HORIZON
from learch.core.scenario import Scenario, parse_scenario

HORIZON_PER_CELL = 8
"""The horizon is this many ticks per cell of the side (at most the scenario limit,
:data:`learch.core.limits.MAX_HORIZON`: 1,000 ticks from S = 125 on)."""
DIRECTIONS = ("up", "left", "right", "down")


def scale_world(size: int, seed: int = 0, agents: int | None = None) -> str:
    """Scenario YAML of the open ``size x size`` world ``seed`` with ``agents`` agents (default
    ``size // 2``; see the module docstring)."""
    if size < 8:
        raise ValueError(f"size must be at least 8, got {size}")
    count = size // 2 if agents is None else agents
    if not 0 <= count <= MAX_AGENTS:
        raise ValueError(f"agents must be in 0..{MAX_AGENTS}, got {count}")
    rng = np.random.default_rng([size, seed, 25])
    starts = [(1, 1), (2, 1), (1, 2)]
    taken: set[tuple[int, int]] = set(starts)
    specs: list[str] = []
    for i in range(count):
        if i % 2 == 0:
            specs.append(_pacer(size, rng, taken))
        else:
            specs.append(_ahead(size, rng, taken))
    waypoints: list[tuple[int, int]] = []
    while len(waypoints) < 3:
        cell = (int(rng.integers(0, size)), int(rng.integers(0, size)))
        previous = waypoints[-1] if waypoints else starts[0]
        if cell not in taken and abs(cell[0] - previous[0]) + abs(cell[1] - previous[1]) >= size // 2:
            waypoints.append(cell)
    name = f"open-{size}-{seed}" if agents is None else f"open-{size}-{seed}-{count}agents"
    lines = [f"name: {name}",
             f'description: "Open {size}x{size} world, {count} agents (seed {seed})."',
             "map: |"]
    lines += ["  " + "." * size for _ in range(size)]
    lines.append("starts: [" + ", ".join(f"[{x}, {y}]" for x, y in starts) + "]")
    lines.append("waypoints: [" + ", ".join(f"[{x}, {y}]" for x, y in waypoints) + "]")
    lines.append(f"horizon: {min(HORIZON_PER_CELL * size, MAX_HORIZON)}")
    if specs:
        lines.append("agents:")
        lines += specs
    return "\n".join(lines) + "\n"


def load_scale_world(size: int, seed: int = 0, agents: int | None = None) -> Scenario:
    """:func:`scale_world` parsed."""
    text = scale_world(size, seed, agents)
    return parse_scenario(text, source=text.split("\n", 1)[0].split(": ", 1)[1])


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
CASES = ((25, 12), (50, 25), (100, 50), (200, 100), (100, 25), (100, 100), (200, 200))
"""The demonstrator's worlds, ``(S, agents)``: the side grows with S/2 agents, then the agents
grow at S = 100 and at S = 200 (up to 200 agents; the scenario limit,
:data:`learch.core.limits.MAX_AGENTS`, is 400)."""
QUICK_CASES = ((10, 5), (12, 6), (14, 7), (16, 8), (14, 3), (14, 14), (16, 16))
"""A quick run's worlds (the keys stay those of :data:`CASES`)."""
STYLE = "smooth"
NOISES = (0.0, 0.1)
LEARNER_NOISE = 0.1
SETTINGS = {"act_calls": 100, "act_model_iterations": 10, "timed_iterations": 3}
QUICK_SETTINGS = {"act_calls": 10, "act_model_iterations": 2, "timed_iterations": 1}
TARGET_CASE = "100x50"
TARGETS = (("seconds", "demonstration at S=100, 50 agents (median s)", 0.1),
           ("peak_rss_mb", "its peak memory (MB)", 150.0))
REFERENCE = Path(__file__).resolve().parents[2] / "benchmarks" / "reference_demonstrator.py"
"""The previous demonstrator, timed beside the current one (a source checkout only)."""


def _quiet(message: str) -> None:
    pass


def run_scale(quick: bool = False, seed: int = 0,
              progress: Callable[[str], None] = _quiet) -> dict:
    """Every scale measurement once (see the module docstring); the JSON-ready result."""
    began = time.perf_counter()
    settings = QUICK_SETTINGS if quick else SETTINGS
    result: dict = {
        "quick": quick, "style": STYLE,
        "memory": "peak RSS of one subprocess per measurement (VmHWM)",
        "baseline_rss_mb": {kind: in_subprocess({"task": "idle", "imports": kind})["peak_rss_mb"]
                            for kind in ("demonstrator", "learner")},
        "reference": str(REFERENCE) if REFERENCE.exists() else None,
        "demonstrator": _demonstrator_cases(quick, progress), "learner": {},
    }
    for label, side in zip(SIZES, QUICK_SIZES if quick else SIZES):
        case = next(c for c in result["demonstrator"].values()
                    if c["side"] == side and c["agents"] == side // 2)
        progress(f"scale {side}: learner (N=5)")
        learner = in_subprocess({"task": "learn", "side": side, "seed": seed, **settings,
                                 "demonstrations": case["new"][f"noise_{LEARNER_NOISE:g}"]
                                 ["demonstrations"]})
        result["learner"][str(label)] = {"side": side, **learner}
    target = result["demonstrator"][TARGET_CASE]["new"]
    result["targets"] = [
        {"name": name, "what": what, "target": f"<= {bound:g}", "noise": noise,
         "measured": target[f"noise_{noise:g}"][name],
         "met": None if quick else bool(target[f"noise_{noise:g}"][name] <= bound),
         **({"measured_cpu": target[f"noise_{noise:g}"]["cpu_seconds"],
             "met_cpu": None if quick else bool(target[f"noise_{noise:g}"]["cpu_seconds"] <= bound)}
            if name == "seconds" else {})}
        for name, what, bound in TARGETS for noise in NOISES]
    result["seconds"] = time.perf_counter() - began
    return result


def _demonstrator_cases(quick: bool, progress) -> dict:
    """Per world of :data:`CASES`: the demonstrator and, in the same run, the reference."""
    cases = {}
    for (side, agents), (real_side, real_agents) in zip(CASES, QUICK_CASES if quick else CASES):
        entry: dict = {"side": real_side, "agents": real_agents, "new": {}, "reference": {}}
        for kind in ("new", "reference") if REFERENCE.exists() else ("new",):
            for noise in NOISES:
                progress(f"scale {real_side}, {real_agents} agents: {kind} demonstrator, "
                         f"noise {noise:g}")
                run = in_subprocess({"task": "demonstrate", "side": real_side,
                                     "agents": real_agents, "noise": noise,
                                     "reference": kind == "reference"})
                entry[kind][f"noise_{noise:g}"] = run
        entry["same_plans"] = {key: entry["reference"][key]["demonstrations"]
                               == entry["new"][key]["demonstrations"] for key in entry["reference"]}
        entry["ratio"] = {f"noise_{noise:g}": {
            key: entry["reference"][f"noise_{noise:g}"][key] / entry["new"][f"noise_{noise:g}"][key]
            for key in ("seconds", "cpu_seconds")} for noise in NOISES} if entry["reference"] else {}
        cases[f"{side}x{agents}"] = entry
    return cases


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
    result["peak_rss_mb"] = peak_rss_mb()
    json.dump(result, sys.stdout)


def peak_rss_mb() -> float:
    """This process's peak resident memory: ``VmHWM`` of ``/proc/self/status`` where there is
    one (Linux keeps ``ru_maxrss`` across ``exec``, so a subprocess would report its parent's
    peak), else ``ru_maxrss``."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / (
        1024 * 1024 if sys.platform == "darwin" else 1024)


def _idle(task: dict) -> dict:
    """Only the imports of a demonstrator or a learner measurement (the memory baseline)."""
    import learch.expert.demonstrator  # noqa: F401
    import learch.repro.scale  # noqa: F401

    if task["imports"] == "learner":
        import learch.demos.files  # noqa: F401
        import learch.learn.learner  # noqa: F401
    return {}


def _demonstrate(task: dict) -> dict:
    """One cold demonstration from each start (a fresh demonstrator each time); with
    ``reference``, the previous demonstrator's (:data:`REFERENCE`)."""
    from learch.expert import Demonstrator

    if task.get("reference"):
        spec = importlib.util.spec_from_file_location("reference_demonstrator", REFERENCE)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        Demonstrator = module.ReferenceDemonstrator  # noqa: N806
    side, agents = task["side"], task.get("agents")
    scenario = load_scale_world(side, 0, None if agents == side // 2 else agents)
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
             "wall s / CPU s (peak MB); the previous one (reference) in the same run, "
             "and reference / new (wall, CPU)"]
    for noise in NOISES:
        lines += ["", f"noise {noise:g}",
                  f"{'S':>5} {'agents':>6}  {'new':>21}  {'reference':>21}  {'ratio':>13}  same plans"]
        for entry in result["demonstrator"].values():
            key = f"noise_{noise:g}"
            cells = [_run_cell(entry[kind].get(key)) for kind in ("new", "reference")]
            ratio = entry["ratio"].get(key)
            cells.append(f"{ratio['seconds']:.1f}x / {ratio['cpu_seconds']:.1f}x" if ratio else "-")
            same = entry.get("same_plans", {}).get(key)
            lines.append(f"{entry['side']:>5} {entry['agents']:>6}  {cells[0]:>21}  {cells[1]:>21}  "
                         f"{cells[2]:>13}  {'-' if same is None else 'yes' if same else 'NO'}")
    lines += ["", "targets (" + TARGET_CASE.replace("x", " x, ") + " agents, new demonstrator)"]
    for target in result["targets"]:
        met = {True: "met", False: "MISSED", None: "not judged"}[target["met"]]
        line = (f"  {target['what']}, noise {target['noise']:g}  {target['target']}  "
                f"measured {target['measured']:.3g}")
        if "measured_cpu" in target:
            met_cpu = {True: "met", False: "MISSED", None: "not judged"}[target["met_cpu"]]
            line += f" wall: {met}; {target['measured_cpu']:.3g} CPU s: {met_cpu}"
        else:
            line += f"  {met}"
        lines.append(line)
    lines += ["", "learner, N=5 on the noise-0.1 demonstrations",
              f"{'S':>5}  {'instances':>9}  {'act() ms':>9}  {'iteration s':>11}  "
              f"{'cache build s':>13}  {'peak MB':>7}"]
    for entry in result["learner"].values():
        lines.append(f"{entry['side']:>5}  {entry['instances']:>9}  {entry['act_ms']:>9.2f}  "
                     f"{entry['train_iteration_s']:>11.3f}  {entry['cache_build_s']:>13.2f}  "
                     f"{entry['peak_rss_mb']:>7.0f}")
    return "\n".join(lines)


def _run_cell(run: dict | None) -> str:
    if run is None:
        return "-"
    return f"{run['seconds']:.3f} / {run['cpu_seconds']:.3f} ({run['peak_rss_mb']:.0f})"
