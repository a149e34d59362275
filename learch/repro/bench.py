"""The benchmark behind ``learch-nav bench`` (docs/design.md §3, last paragraph).

On the bundled ``complex`` scenario with expert demonstrations (the smooth demonstrator with
noise 0.1, seeds 0, 1, ...), in one run:

* ``act()`` latency for N = 1..5, the fast search (:meth:`learch.learn.learner.Learch.act`) and the
  exhaustive reference (:func:`learch.learn.learner.act_exhaustive`, which simulates and featurises
  every valid sequence): the median over many calls on the demonstrator's own worlds, fewer
  calls for the exhaustive search at high N (it is slow). The models are trained for
  ``ACT_MODEL_ITERATIONS`` iterations on the 500-instance set first, so they carry a realistic
  number of stumps. Every exhaustive call is also checked to give the fast search's command.
* One training iteration at N = 1 and N = 5 on 500 and 2,000 instances: the caches (every
  instance's candidate graph and features) are built first and timed separately
  (``cache_build_s``); the figure is the median of the next few iterations' ``seconds``.
* Beyond the paper (docs/design.md §7), at N = 5 in the same run: ``act()`` with the shield and with
  a step-shared cost, and a shared-cost iteration beside an N = 1 one; ``shared_parts`` splits
  the shared-cost iteration into its two big parts, re-run on the trained model's training set:
  AdaBoost on the step pairs of its last iteration (``N`` times the pairs of an N = 1
  iteration) and the loss-augmented search over every instance.
* Peak memory: ``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of the whole process.
* ``train_large``: one N = 5 training iteration on 20,000 instances (the smooth demonstrator
  with noise 0.1, seeds 0, 1, ...), the median of ``LARGE_ITERATIONS`` iterations after the
  caches are built (timed separately), in its own subprocess (:mod:`learch.repro.probe`),
  whose peak RSS is the figure's memory (also per instance, above the imports' peak). Its
  targets (at most 2 s, at most 2 GB) are reported in that section.
* ``reference``: the same probes run against the previous implementation
  (:mod:`learch.repro.reference`, the library at an earlier commit) in the same run, on the
  same demonstrations: the 20,000-instance iteration and its memory, and ``act()`` at N=5 with
  the shield and with the shared cost (models of 500 instances, ``ACT_MODEL_ITERATIONS``
  iterations); each figure beside its reference as ``new / reference``, and how many of
  ``act()``'s commands the two implementations' models share (held-out worlds for the large
  model: the smooth demonstrator with noise 0.3, seeds 101-103).
* ``load_average``: ``os.getloadavg()`` at the start and the end of the run (the machine is
  shared: a busy machine's figures are slower, the same-run ratios less so).

Targets (a 2-core machine): ``act()`` at N=5 at most 5 ms median and at least 50x faster than
exhaustive; with the shield, and with the shared cost (and the shield), at most 1 ms median;
one N=5 iteration on 2,000 instances at most 2 s; an N=5 iteration at most 3x the cost of an
N=1 iteration (2,000 instances).

``quick=True`` is a smoke run for tests: the training sets hold a tenth of the instances (the
keys stay ``"500"`` and ``"2000"``, ``train_instances`` gives the real counts), few calls and
iterations; its figures are not judged against the targets. ``train_large`` then holds 200
instances (the key stays ``"20000"``).

``gym``: the Gymnasium environments' steps/s beside a do-nothing environment and the
reference path, and the batched environment's (:mod:`learch.repro.bench_gym`).

``learch-nav bench --scale`` runs :func:`learch.repro.scale.run_scale` instead.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import resource
import statistics
import sys
import time
from typing import Callable

from learch.demos.files import Demonstration
from learch.repro.bench_gym import format_gym, gym_section
from learch.repro.reference import REFERENCE_COMMIT, reference_tree, remove_tree

SCENARIO = "complex"
NOISE = 0.1
STEPS = (1, 2, 3, 4, 5)
TRAIN_STEPS = (1, 5)
SIZES = (500, 2000)
ACT_MODEL_ITERATIONS = 30

FULL = {
    "size_divisor": 1,
    "act_model_iterations": ACT_MODEL_ITERATIONS,
    "fast_calls": 300,
    "exhaustive_calls": {1: 100, 2: 60, 3: 30, 4: 10, 5: 5},
    "timed_iterations": 5,
    "noise": NOISE,
}
QUICK = {
    "size_divisor": 10,
    "act_model_iterations": 3,
    "fast_calls": 20,
    "exhaustive_calls": {1: 5, 2: 3, 3: 2, 4: 1, 5: 1},
    "timed_iterations": 1,
    "noise": 0.0,
}

LARGE = 20_000
LARGE_ITERATIONS = 3
RATIO_KEYS = ("train_iteration_s", "cache_build_s", "peak_rss_mb", "kb_per_instance")
"""The large run's figures given as ``this implementation / reference``."""
CHECK_NOISE = 0.3
CHECK_SEEDS = (101, 102, 103)
"""Held-out demonstrations whose worlds the large models' ``act()`` commands are compared on."""
LARGE_TARGETS = (
    ("train_iteration_s", "one N=5 iteration, 20,000 instances (s)", "<=", 2.0),
    ("peak_rss_mb", "peak memory of that training run (MB)", "<=", 2048.0),
)

TARGETS = (
    ("act_ms_fast_5", "act() at N=5, fast search (median ms)", "<=", 5.0),
    ("act_speedup_5", "act() at N=5, exhaustive / fast", ">=", 50.0),
    ("train_iteration_s_5_2000", "one N=5 iteration, 2,000 instances (s)", "<=", 2.0),
    ("train_ratio_5_1_2000", "N=5 iteration / N=1 iteration, 2,000 instances", "<=", 3.0),
    ("act_ms_shield_5", "act() at N=5 with the shield (median ms)", "<=", 1.0),
    ("act_ms_shared_5", "act() at N=5, shared cost + shield (median ms)", "<=", 1.0),
    ("act_shield_ratio_5", "act() at N=5, shield / off, same run", "<=", 1.5),
    ("train_ratio_shared_5_1", "shared-cost N=5 iteration / N=1 iteration", "<=", 2.0),
)


def _quiet(message: str) -> None:
    pass


def _peak_rss_mb() -> float:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    # Linux reports kilobytes, macOS bytes.
    return peak / (1024 * 1024) if sys.platform == "darwin" else peak / 1024


def instance_count(demos, n_steps: int) -> int:
    from learch.learn.training_set import demonstration_instances

    return sum(len(demonstration_instances(d, n_steps)) for d in demos)


def training_set(pool: list[Demonstration], n_steps: int, target: int) -> list[Demonstration]:
    """Whole demonstrations from ``pool`` in order, the last one cut, for ``target`` instances.

    A cut demonstration stops before its last waypoint, so it gives ``L - N + 1`` instances.
    """
    from learch.learn.training_set import demonstration_instances

    chosen: list[Demonstration] = []
    total = 0
    for demo in pool:
        count = len(demonstration_instances(demo, n_steps))
        if total + count <= target:
            chosen.append(demo)
            total += count
        else:
            missing = target - total
            if missing > 0:
                chosen.append(Demonstration(
                    scenario=demo.scenario, start=demo.start,
                    commands=demo.commands[:missing + n_steps - 1], source=demo.source,
                    seed=demo.seed, created=demo.created))
                total += missing
            break
        if total == target:
            break
    if total < target:
        raise ValueError(f"the demonstration pool holds only {total} instances, {target} wanted")
    return chosen


def _demonstration_pool(scenario, target: int, noise: float) -> list[Demonstration]:
    """Expert demonstrations, seeds 0, 1, ..., until they hold ``target`` instances at N=5."""
    from learch.expert.demonstrator import Demonstrator

    expert = Demonstrator("smooth", noise=noise)
    pool: list[Demonstration] = []
    seed, total = 0, 0
    while total < target + len(scenario.starts) * 10:  # counted as they come, not recounted
        pool.append(expert.demonstrate(scenario, seed=seed, created="1970-01-01T00:00:00+00:00"))
        total += instance_count(pool[-1:], max(STEPS))
        seed += 1
    return pool


def _latencies(function: Callable, worlds: list, calls: int) -> tuple[list, list, list]:
    """Wall-clock and CPU seconds (this thread's: other work on a shared machine does not
    inflate it) of ``function`` over ``calls`` worlds (cycled), and its answers."""
    times, cpu, answers = [], [], []
    for i in range(calls):
        began, began_cpu = time.perf_counter(), time.thread_time()
        answers.append(function(worlds[i % len(worlds)]))
        cpu.append(time.thread_time() - began_cpu)
        times.append(time.perf_counter() - began)
    return times, cpu, answers


def _median_ms(function: Callable, worlds: list, calls: int) -> tuple[float, list]:
    """The median latency of ``function`` over ``calls`` worlds (cycled), and its answers."""
    times, _, answers = _latencies(function, worlds, calls)
    return 1000.0 * statistics.median(times), answers


def _fit_timed(demos, n_steps: int, n_iter: int, seed: int, **options):
    """A model whose caches are built (timed), then ``n_iter`` iterations; ``(model, build_s,
    cpu_s)``, ``cpu_s`` the mean CPU seconds of one of those iterations."""
    from learch.learn.learner import Learch

    model = Learch(n_steps=n_steps, random_state=seed, safety="off", **options)
    began = time.perf_counter()
    model.partial_fit(demos, n_iter=0)
    build = time.perf_counter() - began
    began_cpu = time.process_time()
    model.partial_fit([], n_iter=n_iter)
    return model, build, (time.process_time() - began_cpu) / max(n_iter, 1)


def run_benchmark(quick: bool = False, seed: int = 0,
                  progress: Callable[[str], None] = _quiet) -> dict:
    """Run every measurement once; returns the JSON-ready result (see the module docstring)."""
    from learch.core.scenario import load_scenario

    settings = QUICK if quick else FULL
    began = time.perf_counter()
    load_start = os.getloadavg()
    scenario = load_scenario(SCENARIO)
    sizes = {str(size): size // settings["size_divisor"] for size in SIZES}
    progress(f"demonstrations of {SCENARIO} (noise {settings['noise']})")
    pool = _demonstration_pool(scenario, max(sizes.values()), settings["noise"])
    worlds = [w for d in pool for w in d.worlds()[:-1]]
    training = _Training()
    act = _act_latencies(pool, worlds, sizes, settings, seed, training, progress)
    _training_iterations(pool, sizes, settings, seed, training, progress)
    result = {
        "scenario": SCENARIO,
        "quick": quick,
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "platform": platform.platform()},
        "demonstrations": {"count": len(pool), "noise": settings["noise"],
                           "worlds_for_act": len(worlds)},
        "act_ms": {"fast": act.fast, "exhaustive": act.exhaustive},
        "beyond": act.beyond,
        "shared_parts": act.shared_parts,
        "act_calls": act.calls,
        "act_speedup": {n: act.exhaustive[n] / act.fast[n] for n in act.fast},
        "act_searches_agree": bool(act.agree),
        "train_iteration_s": training.seconds,
        "cache_build_s": training.build,
        "train_instances": training.counts,
        "train_ratio_5_1": {label: training.seconds["5"][label] / training.seconds["1"][label]
                            for label in sizes},
        "peak_rss_mb": _peak_rss_mb(),
        "seconds": time.perf_counter() - began,
    }
    result["targets"] = _targets(result, quick)
    from learch.repro.bench_reference import act_reference, train_large

    tree, implementation = reference_tree()
    try:
        result["reference"] = {"implementation": implementation,
                               "commit": REFERENCE_COMMIT if tree is not None else None}
        result["train_large"] = train_large(quick, seed, progress, tree)
        result["reference"]["act"] = act_reference(pool, sizes, settings, seed, progress, tree)
    finally:
        remove_tree(tree)
    from learch.repro.bench_teach import run_teach_bench  # docs/design.md §8: retraining to teach

    result["teach"] = run_teach_bench(quick, seed, progress)
    result["gym"] = gym_section(quick, seed, progress)
    result["load_average"] = {"start": list(load_start), "end": list(os.getloadavg())}
    result["seconds"] = time.perf_counter() - began
    return result


@dataclasses.dataclass
class _Training:
    """One training iteration's cost per N (``"1"``, ``"5"``) and training-set label."""

    seconds: dict[str, dict[str, float]] = dataclasses.field(
        default_factory=lambda: {str(n): {} for n in TRAIN_STEPS})
    build: dict[str, dict[str, float]] = dataclasses.field(
        default_factory=lambda: {str(n): {} for n in TRAIN_STEPS})
    counts: dict[str, dict[str, int]] = dataclasses.field(
        default_factory=lambda: {str(n): {} for n in TRAIN_STEPS})

    def record(self, n: int, label: str, model, seconds: float, build: float) -> None:
        self.seconds[str(n)][label] = seconds
        self.build[str(n)][label] = build
        self.counts[str(n)][label] = model.n_instances_


@dataclasses.dataclass
class _Act:
    """``act()`` latencies per N, fast and exhaustive, and whether their answers agree."""

    fast: dict[str, float] = dataclasses.field(default_factory=dict)
    exhaustive: dict[str, float] = dataclasses.field(default_factory=dict)
    beyond: dict[str, float] = dataclasses.field(default_factory=dict)
    """At N=5 in the same run (docs/design.md §7): ``off``, ``shield``, ``shared`` (shared cost, shield)
    act() medians, and ``shared_iteration_s`` / ``indexed_iteration_s`` (N=5) beside the N=1
    iteration ``iteration_1_s``."""
    shared_parts: dict[str, float] = dataclasses.field(default_factory=dict)
    """``boost_s`` and ``search_s``: the parts of one shared-cost N=5 iteration (:func:`_shared_parts`)."""
    calls: dict[str, dict[str, int]] = dataclasses.field(
        default_factory=lambda: {"fast": {}, "exhaustive": {}})
    agree: bool = True


def _act_latencies(pool, worlds, sizes: dict, settings: dict, seed: int, training: _Training,
                   progress) -> _Act:
    """``act()`` latency per N on models trained on the small set (its iterations timed too)."""
    from learch.learn.learner import act_exhaustive

    act = _Act()
    small_label = str(SIZES[0])
    for n in STEPS:
        demos = training_set(pool, n, sizes[small_label])
        progress(f"N={n}: training on {sizes[small_label]} instances")
        model, build_s, cpu_s = _fit_timed(demos, n, settings["act_model_iterations"], seed)
        if n in TRAIN_STEPS:
            timed = [r.seconds for r in model.history_[:settings["timed_iterations"]]]
            training.record(n, small_label, model, statistics.median(timed), build_s)
        progress(f"N={n}: act() latency")
        n_fast, n_exh = settings["fast_calls"], settings["exhaustive_calls"][n]
        act.fast[str(n)], fast_answers = _median_ms(model.act, worlds, n_fast)
        act.exhaustive[str(n)], exh_answers = _median_ms(lambda w: act_exhaustive(model, w),
                                                         worlds, n_exh)
        act.calls["fast"][str(n)] = n_fast
        act.calls["exhaustive"][str(n)] = n_exh
        act.agree &= fast_answers[:n_exh] == exh_answers[:n_fast]
        if n == 1:
            act.beyond["iteration_1_s"] = statistics.median(r.seconds for r in model.history_)
            act.beyond["iteration_1_cpu_s"] = cpu_s
        if n == 5:
            act.beyond["indexed_iteration_cpu_s"] = cpu_s
            _beyond_latencies(act, model, demos, worlds, settings, seed, progress)
    return act


def _beyond_latencies(act: _Act, model, demos, worlds, settings: dict, seed: int, progress) -> None:
    """The shield and the shared cost at N=5, timed beside the plain act() in the same run."""
    calls = settings["fast_calls"]
    progress("N=5: act() with the shield, and a shared-cost model")
    b = act.beyond

    def median_ms(key: str, function: Callable) -> None:  # wall-clock and CPU (_latencies)
        times, cpu, _ = _latencies(function, worlds, calls)
        b[key], b[key + "_cpu"] = 1000.0 * statistics.median(times), 1000.0 * statistics.median(cpu)

    median_ms("off", lambda w: model.act(w, safety="off"))
    median_ms("shield", lambda w: model.act(w, safety="shield"))
    shared, _, b["shared_iteration_cpu_s"] = _fit_timed(demos, 5, settings["act_model_iterations"],
                                                        seed, cost="shared")
    median_ms("shared", lambda w: shared.act(w, safety="shield"))
    b["shared_iteration_s"] = statistics.median(r.seconds for r in shared.history_)
    b["indexed_iteration_s"] = statistics.median(r.seconds for r in model.history_)
    act.shared_parts = _shared_parts(shared, settings["timed_iterations"])


def _shared_parts(model, repeats: int) -> dict[str, float]:
    """Median seconds of the two big parts of one iteration of ``model``, re-run on its
    training set after its last iteration: AdaBoost on that iteration's example pairs
    (``boost_s``) and the loss-augmented search over every instance (``search_s``). Reads the
    learner's training set (``_training``, ``_current``): these figures explain an
    iteration's cost, they are no API."""
    from learch.learn.boosting import boost, example_pairs

    data, a_star = model._training, model._current[0]
    refined = model.refine == "always" or (model.refine == "auto" and model.refine_active_)
    positive, negative, weights = example_pairs(data.sequence_features(a_star),
                                                data.sequence_features(data.demo_row),
                                                model.n_steps, model.cost, refined, data.weights)

    def median_s(function: Callable) -> float:
        times = []
        for _ in range(max(repeats, 3)):
            began = time.perf_counter()
            function()
            times.append(time.perf_counter() - began)
        return statistics.median(times)

    return {
        "boost_s": median_s(lambda: boost(positive, negative, weights, n_stumps=model.n_stumps, seed=0,
                                          eta=1.0, n_steps=model.n_steps, cost=model.cost)),
        "search_s": median_s(data.evaluate),
        "pairs": int(weights.sum()),
    }


def _training_iterations(pool, sizes: dict, settings: dict, seed: int, training: _Training,
                         progress) -> None:
    """Training iterations at N in :data:`TRAIN_STEPS` on every set but the small one."""
    for label, size in sizes.items():
        if label == str(SIZES[0]):
            continue
        for n in TRAIN_STEPS:
            progress(f"N={n}: training iterations on {size} instances")
            demos = training_set(pool, n, size)
            model, build_s, _ = _fit_timed(demos, n, settings["timed_iterations"], seed)
            training.record(n, label, model,
                            statistics.median(r.seconds for r in model.history_), build_s)


def _targets(result: dict, quick: bool) -> list[dict]:
    """Each of :data:`TARGETS` with its measured figure (not judged on a quick run)."""
    big, b = str(SIZES[-1]), result["beyond"]
    measured = {
        "act_ms_fast_5": result["act_ms"]["fast"]["5"],
        "act_speedup_5": result["act_speedup"]["5"],
        "train_iteration_s_5_2000": result["train_iteration_s"]["5"][big],
        "train_ratio_5_1_2000": result["train_ratio_5_1"][big],
        "act_ms_shield_5": result["beyond"]["shield"],
        "act_ms_shared_5": result["beyond"]["shared"],
        "act_shield_ratio_5": result["beyond"]["shield"] / result["beyond"]["off"],
        "train_ratio_shared_5_1": (result["beyond"]["shared_iteration_s"]
                                   / result["beyond"]["iteration_1_s"]),
    }
    cpu = {"act_ms_shield_5": b.get("shield_cpu"), "act_ms_shared_5": b.get("shared_cpu"),  # per CPU s
           "train_ratio_shared_5_1": (b["shared_iteration_cpu_s"] / b["iteration_1_cpu_s"]
                                      if "shared_cpu" in b else None)}
    return [
        {
            "name": name,
            "what": what,
            "target": f"{op} {bound:g}",
            "measured": measured[name],
            "met": None if quick else bool(measured[name] <= bound if op == "<="
                                           else measured[name] >= bound),
            **({"measured_cpu": cpu[name],
                "met_cpu": None if quick else bool(cpu[name] <= bound)}
               if cpu.get(name) is not None else {}),
        }
        for name, what, op, bound in TARGETS
    ]


def format_table(result: dict) -> str:
    from learch.repro.bench_reference import act_and_load_lines, reference_lines

    """The result as readable text: latencies, training, memory, targets."""
    lines = [f"learch-nav bench on {result['scenario']}"
             + (" (quick smoke run: figures not judged)" if result["quick"] else "")
             + f", {result['machine']['cpus']} CPUs, {result['seconds']:.0f} s"]
    lines.append("")
    lines.append("act() latency, median ms (calls)")
    lines.append(f"{'N':>3}  {'fast':>14}  {'exhaustive':>16}  {'speedup':>8}")
    fast, exh = result["act_ms"]["fast"], result["act_ms"]["exhaustive"]
    calls = result["act_calls"]
    for n in fast:
        lines.append(f"{n:>3}  {fast[n]:>8.2f} ({calls['fast'][n]:>3})  "
                     f"{exh[n]:>10.2f} ({calls['exhaustive'][n]:>3})  "
                     f"{result['act_speedup'][n]:>7.0f}x")
    lines.append(f"fast and exhaustive searches agree on every checked world: "
                 f"{'yes' if result['act_searches_agree'] else 'NO'}")
    b = result["beyond"]
    lines.append(f"N=5 in the same run: act() off {b['off']:.2f} ms, shield {b['shield']:.2f} ms, "
                 f"shared cost + shield {b['shared']:.2f} ms; one iteration indexed "
                 f"{b['indexed_iteration_s']:.3f} s, shared {b['shared_iteration_s']:.3f} s, "
                 f"N=1 {b['iteration_1_s']:.3f} s")
    lines += [] if "shield_cpu" not in b else [
        f"  per CPU second: act() off {b['off_cpu']:.2f} ms, shield {b['shield_cpu']:.2f} ms, "
        f"shared + shield {b['shared_cpu']:.2f} ms; one iteration (mean CPU s) indexed "
        f"{b['indexed_iteration_cpu_s']:.3f}, shared {b['shared_iteration_cpu_s']:.3f}, N=1 "
        f"{b['iteration_1_cpu_s']:.3f} (shared / N=1 "
        f"{b['shared_iteration_cpu_s'] / b['iteration_1_cpu_s']:.2f}x)"]
    parts = result.get("shared_parts")
    if parts:
        lines.append(f"  the shared-cost iteration's parts: AdaBoost on {parts['pairs']} step pairs "
                     f"{parts['boost_s']:.3f} s ({parts['boost_s'] / b['iteration_1_s']:.2f}x N=1), "
                     f"loss-augmented search {parts['search_s']:.3f} s "
                     f"({parts['search_s'] / b['iteration_1_s']:.2f}x N=1)")
    lines.append("")
    lines.append("one training iteration, median s (cache build s, instances)")
    for n, by_size in result["train_iteration_s"].items():
        parts = [f"{label}: {seconds:.3f} ({result['cache_build_s'][n][label]:.2f}, "
                 f"{result['train_instances'][n][label]})" for label, seconds in by_size.items()]
        lines.append(f"  N={n}  " + "   ".join(parts))
    lines.append("")
    lines.append(f"peak RSS {result['peak_rss_mb']:.0f} MB")
    large = result.get("train_large")
    if large is not None:
        lines.append("")
        lines.append(f"one N=5 iteration on {large['instances']} instances "
                     f"({large['demonstrations']} demonstrations), in its own process: "
                     f"median {large['train_iteration_s']:.2f} s "
                     f"({large['train_iteration_cpu_s']:.2f} s CPU) of "
                     f"{len(large['iterations_s'])}, cache build {large['cache_build_s']:.1f} s "
                     f"({large['cache_build_cpu_s']:.1f} s CPU), "
                     f"peak RSS {large['peak_rss_mb']:.0f} MB "
                     f"({large['kb_per_instance']:.1f} KB per instance above the imports)")
        lines += reference_lines(result, large)
    lines += act_and_load_lines(result)
    teach = result.get("teach")
    if teach is not None:
        from learch.repro.bench_teach import format_teach

        lines += [""] + format_teach(teach)
    gym = result.get("gym", {})
    if gym:
        lines.extend([""] + format_gym(gym))
    lines.append("")
    lines.append("targets")
    for target in (result["targets"] + (large["targets"] if large is not None else [])
                   + (teach["targets"] if teach is not None else []) + gym.get("targets", [])):
        met = {True: "met", False: "MISSED", None: "not judged"}[target["met"]]
        line = f"  {target['what']:<50} {target['target']:>6}  measured {target['measured']:.3g}  {met}"
        if "measured_cpu" in target:
            met_cpu = {True: "met", False: "MISSED", None: "not judged"}[target["met_cpu"]]
            line += f" (per CPU second {target['measured_cpu']:.3g}: {met_cpu})"
        lines.append(line)
    return "\n".join(lines)
