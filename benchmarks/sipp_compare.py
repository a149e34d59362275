"""The forward search against the safe-interval search (learch/expert/sipp.py) on the
demonstrator's own questions: the scripted demonstrator (``smooth``, cold: a fresh one per
demonstration) runs its demonstrations; every forward search it makes is timed, and the
interval search's value from the same world is timed beside it (CPU seconds,
``time.process_time``) and checked against the plan's.

``python benchmarks/sipp_compare.py`` runs every case, each in its own process, and prints a
Markdown table; ``--growth`` the same for whole demonstrations on the worlds of
``learch-nav bench --scale``; ``--case S AGENTS NOISE`` and ``--search S AGENTS NOISE MODE``
run one and print JSON.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import time

CASES = [(50, 25), (50, 50), (100, 25), (100, 50)]
GROWTH = [(25, 12), (50, 25), (100, 50), (200, 100), (100, 25), (100, 100), (200, 200)]
"""``--growth``: the worlds of ``learch-nav bench --scale`` (learch/repro/scale.py ``CASES``)."""
NOISES = (0.0, 0.1)


def run_search(side: int, agents: int, noise: float, mode: str) -> dict:
    """Demonstrations with the demonstrator's forward search (``forward``) or with the
    interval search first, the forward search where it gives no plan (``intervals``): CPU
    seconds per demonstration, the commands, peak memory."""
    import learch.expert.demonstrator as demonstrator_module
    from learch.repro.scale import load_scale_world

    scenario = load_scale_world(side, 0, agents)
    fallbacks = [0]
    if mode == "intervals":  # count the questions the interval search leaves to the forward one
        forward = demonstrator_module.search_tracks

        def counted(*args, **kwargs):
            fallbacks[0] += 1
            return forward(*args, **kwargs)

        demonstrator_module.search_tracks = counted
    seconds, demos = [], []
    for i, start in enumerate(scenario.starts[:3]):
        expert = demonstrator_module.Demonstrator("smooth", noise, search=mode)
        begin = time.process_time()
        demo = expert.demonstrate(scenario, start=start, seed=i, created="x")
        seconds.append(time.process_time() - begin)
        demos.append("".join(c[0] for c in demo.commands))
    return {"seconds": statistics.median(seconds), "demonstrations": demos,
            "fallbacks": fallbacks[0],
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def run_case(side: int, agents: int, noise: float) -> dict:
    import learch.expert.demonstrator as demonstrator_module
    from learch.expert.forward import search_tracks
    from learch.expert.sipp import interval_value
    from learch.repro.scale import load_scale_world

    scenario = load_scale_world(side, 0, agents)
    timing = {"forward": 0.0, "interval": 0.0, "searches": 0, "mismatch": 0, "no_value": 0}

    def timed(tables, world, last, limit=None, known=None):
        start = time.process_time()
        plan = search_tracks(tables, world, last, limit=limit, known=known)
        middle = time.process_time()
        value = interval_value(tables, world, last)
        timing["interval"] += time.process_time() - middle
        timing["forward"] += middle - start
        timing["searches"] += 1
        if value is None:
            timing["no_value"] += 1
        elif plan is None or (plan.collisions, plan.cost) != (0, value):
            timing["mismatch"] += 1
        return plan

    demonstrator_module.search_tracks = timed
    rows = []
    for i, start in enumerate(scenario.starts[:3]):
        for key in ("forward", "interval", "searches", "mismatch", "no_value"):
            timing[key] = 0
        expert = demonstrator_module.Demonstrator("smooth", noise)
        begin = time.process_time()
        demo = expert.demonstrate(scenario, start=start, seed=i, created="x")
        total = time.process_time() - begin
        rows.append(dict(timing, total=total, ticks=len(demo.commands)))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    med = {key: statistics.median(r[key] for r in rows)
           for key in ("forward", "interval", "total", "searches")}
    return {"side": side, "agents": agents, "noise": noise, "median": med, "rows": rows,
            "mismatch": sum(r["mismatch"] for r in rows),
            "no_value": sum(r["no_value"] for r in rows), "peak_rss_mb": peak}


def main() -> None:
    if sys.argv[1:2] == ["--search"]:
        side, agents, noise = int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
        print(json.dumps(run_search(side, agents, noise, sys.argv[5])))
        return
    if sys.argv[1:2] == ["--case"]:
        side, agents, noise = int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
        print(json.dumps(run_case(side, agents, noise)))
        return
    if sys.argv[1:2] == ["--growth"]:
        growth()
        return
    print(f"load average at start: {os.getloadavg()}")
    print("| S | agents | noise | forward demo s | intervals demo s | ratio | same demos "
          "| interval fallbacks | peak MB fwd / int | searches | forward search s "
          "| interval value s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")

    def child(*args):
        out = subprocess.run([sys.executable, __file__, *map(str, args)],
                             capture_output=True, text=True, check=True)
        return json.loads(out.stdout)

    for side, agents in CASES:
        for noise in NOISES:
            fwd = child("--search", side, agents, noise, "forward")
            ivl = child("--search", side, agents, noise, "intervals")
            val = child("--case", side, agents, noise)
            m = val["median"]
            same = fwd["demonstrations"] == ivl["demonstrations"]
            print(f"| {side} | {agents} | {noise:g} | {fwd['seconds']:.3f} | "
                  f"{ivl['seconds']:.3f} | {ivl['seconds'] / fwd['seconds']:.2f} | {same} | "
                  f"{ivl['fallbacks']} | {fwd['peak_rss_mb']:.0f} / {ivl['peak_rss_mb']:.0f} | "
                  f"{m['searches']:g} | {m['forward']:.3f} | {m['interval']:.3f} |", flush=True)
    print(f"load average at end: {os.getloadavg()}")


def growth() -> None:
    """Forward against interval plan search over the scale worlds (demonstrations only)."""
    print(f"load average at start: {os.getloadavg()}")
    print("| S | agents | noise | forward demo s | intervals demo s | ratio | same demos "
          "| peak MB fwd / int |")
    print("|---|---|---|---|---|---|---|---|")
    for side, agents in GROWTH:
        for noise in NOISES:
            runs = []
            for mode in ("forward", "intervals"):
                out = subprocess.run([sys.executable, __file__, "--search", str(side),
                                      str(agents), str(noise), mode],
                                     capture_output=True, text=True, check=True)
                runs.append(json.loads(out.stdout))
            fwd, ivl = runs
            print(f"| {side} | {agents} | {noise:g} | {fwd['seconds']:.3f} | "
                  f"{ivl['seconds']:.3f} | {ivl['seconds'] / fwd['seconds']:.2f} | "
                  f"{fwd['demonstrations'] == ivl['demonstrations']} | "
                  f"{fwd['peak_rss_mb']:.0f} / {ivl['peak_rss_mb']:.0f} |", flush=True)
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
