"""The previous implementation measured in the same run as this one (``learch-nav bench``):
the 20,000-instance N=5 iteration and ``act()`` at N=5, each in a probe subprocess
(:mod:`learch.repro.probe`) of this package and of the reference tree
(:mod:`learch.repro.reference`), on the same demonstrations; and their lines of the table.
"""

from __future__ import annotations

from learch.repro.bench import (CHECK_NOISE, CHECK_SEEDS, LARGE, LARGE_ITERATIONS, LARGE_TARGETS,
                                NOISE, RATIO_KEYS, SCENARIO, SIZES, _demonstration_pool,
                                training_set)
from learch.repro.reference import HERE, run_probe


def _encoded(demos) -> list[dict]:
    """Demonstrations as the probe reads them (start, seed, command letters)."""
    from learch.core.world import COMMAND_LETTER

    return [{"start": list(d.start), "seed": d.seed,
             "commands": "".join(COMMAND_LETTER[c] for c in d.commands)} for d in demos]


def _ratio(new: float, reference: float) -> float | None:
    """``new / reference``; ``None`` when the reference is 0 (a small run's memory above the
    imports' peak can be 0)."""
    return new / reference if reference else None


def _same(a: list, b: list) -> dict:
    return {"same": sum(x == y for x, y in zip(a, b)), "checked": len(a)}


def train_large(quick: bool, seed: int, progress, tree) -> dict:
    """One N=5 iteration on :data:`LARGE` instances, in a subprocess (its peak RSS), and the
    same run of the reference implementation in ``tree`` (``None``: none)."""
    from learch.core.scenario import load_scenario
    from learch.expert.demonstrator import Demonstrator

    instances = LARGE // 100 if quick else LARGE
    scenario = load_scenario(SCENARIO)
    progress(f"demonstrations for {instances} instances at N=5")
    demos = training_set(_demonstration_pool(scenario, instances, NOISE), 5, instances)
    held_out = Demonstrator("smooth", noise=CHECK_NOISE)
    check = [held_out.demonstrate(scenario, seed=s, created="1970-01-01T00:00:00+00:00")
             for s in (CHECK_SEEDS[:1] if quick else CHECK_SEEDS)]
    task = {"task": "train", "scenario": SCENARIO, "n_steps": 5, "cost": "indexed", "seed": seed,
            "timed_iterations": 1 if quick else LARGE_ITERATIONS,
            "demonstrations": _encoded(demos), "check": _encoded(check)}
    progress(f"N=5: training iterations on {instances} instances (own process)")
    run = run_probe(task, HERE)
    commands = run.pop("commands")
    run["label"] = str(LARGE)
    run["demonstrations"] = len(demos)
    run["memory"] = "peak RSS of its own subprocess (VmHWM)"
    run["targets"] = [
        {"name": name, "what": what, "target": f"{op} {bound:g}", "measured": run[name],
         "met": None if quick else bool(run[name] <= bound)}
        for name, what, op, bound in LARGE_TARGETS
    ]
    if tree is not None:
        progress("N=5: the same on the reference implementation (own process)")
        reference = run_probe(task, tree)
        run["reference"] = reference
        run["ratio"] = {key: _ratio(run[key], reference[key]) for key in RATIO_KEYS}
        run["commands_agree"] = _same(commands, reference.pop("commands"))
    return run


def act_reference(pool, sizes: dict, settings: dict, seed: int, progress, tree) -> dict:
    """``act()`` at N=5 (shield off, shield, shared cost + shield) measured by the probe in a
    subprocess of this implementation and of the reference, on the same 500-instance set."""
    demos = training_set(pool, 5, sizes[str(SIZES[0])])
    task = {"task": "act", "scenario": SCENARIO, "n_steps": 5, "seed": seed,
            "iterations": settings["act_model_iterations"], "calls": settings["fast_calls"],
            "demonstrations": _encoded(demos)}
    progress("N=5: act() in a subprocess, this implementation")
    new = run_probe(task, HERE)
    out = {"calls": settings["fast_calls"], "ms": new["ms"]}
    if tree is not None:
        progress("N=5: act() in a subprocess, the reference implementation")
        reference = run_probe(task, tree)
        out["reference_ms"] = reference["ms"]
        out["ratio"] = {name: new["ms"][name] / reference["ms"][name] for name in new["ms"]}
        out["commands_agree"] = {name: _same(new["commands"][name], reference["commands"][name])
                                 for name in new["commands"]}
    return out


def reference_lines(result: dict, large: dict) -> list[str]:
    """The table's lines comparing the 20,000-instance run with the reference's (none
    without a reference)."""
    reference = large.get("reference")
    if reference is None:
        return []
    lines: list[str] = []
    ratio = large["ratio"]
    agree = large["commands_agree"]
    lines.append(f"  reference ({result['reference']['implementation']}), same run: "
                 f"median {reference['train_iteration_s']:.2f} s, cache build "
                 f"{reference['cache_build_s']:.1f} s, peak RSS "
                 f"{reference['peak_rss_mb']:.0f} MB "
                 f"({reference['kb_per_instance']:.1f} KB per instance)")
    shown = {key: "n/a" if value is None else f"{value:.2f}x" for key, value in ratio.items()}
    lines.append(f"  new / reference: iteration {shown['train_iteration_s']}, cache "
                 f"build {shown['cache_build_s']}, peak RSS "
                 f"{shown['peak_rss_mb']}; act() commands equal on "
                 f"{agree['same']} of {agree['checked']} held-out worlds")
    return lines


def act_and_load_lines(result: dict) -> list[str]:
    """The table's lines of ``act()`` in a subprocess (with the reference's) and of the load
    average at the start and the end of the run."""
    lines: list[str] = []
    act = result.get("reference", {}).get("act")
    if act is not None:
        lines.append("")
        lines.append(f"act() at N=5 in a subprocess, median ms of {act['calls']} calls"
                     + ("" if "reference_ms" in act else " (no reference)"))
        for name, label in (("off", "shield off"), ("shield", "shield"),
                            ("shared", "shared cost + shield")):
            line = f"  {label:<22} {act['ms'][name]:>7.3f}"
            if "reference_ms" in act:
                agree = act["commands_agree"][name]
                line += (f"   reference {act['reference_ms'][name]:>7.3f}   new / reference "
                         f"{act['ratio'][name]:.2f}x   same command {agree['same']}/{agree['checked']}")
            lines.append(line)
    load = result.get("load_average")
    if load is not None:
        lines.append("")
        lines.append("load average (1, 5, 15 min) at the start "
                     + ", ".join(f"{v:.2f}" for v in load["start"]) + "; at the end "
                     + ", ".join(f"{v:.2f}" for v in load["end"]))
    return lines
