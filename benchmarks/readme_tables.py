"""The README's speed tables, written from one run of ``learch-nav bench --json`` (and,
optionally, one of ``learch-nav bench --scale --json``), so that every figure of those tables
comes from the same run, with its date and the machine's load:

    learch-nav bench --json > bench.json
    learch-nav bench --scale --json > scale.json
    python benchmarks/readme_tables.py bench.json --scale scale.json --date 2026-12-24

prints Markdown: the targets with their same-run references (met or missed, on the wall clock
and per CPU second where the bench measures both), ``act()`` for N = 1..5 against the
exhaustive search, the training iterations, and the demonstrator on generated worlds.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _verdict(met) -> str:
    return {True: "met", False: "**missed**", None: "not judged"}[met]


def _load(result: dict) -> str:
    start, end = result["load_average"]["start"], result["load_average"]["end"]
    return (f"load average {start[0]:.1f} / {start[1]:.1f} / {start[2]:.1f} at the start, "
            f"{end[0]:.1f} / {end[1]:.1f} / {end[2]:.1f} at the end (1, 5, 15 minutes)")


def _number(value: float) -> str:
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}"


def _targets(result: dict, scale: dict | None) -> list[str]:
    rows = ["| target | bound | measured | per CPU second | |", "| --- | --- | --- | --- | --- |"]
    extra = [result.get("train_large", {}), result.get("teach", {}), result.get("gym", {})]
    scaled = [dict(t, what=f"{t['what']}, noise {t['noise']:g} (`--scale`)")
              for t in (scale or {}).get("targets", [])]
    for target in (result["targets"] + [t for part in extra for t in part.get("targets", [])]
                   + scaled):
        cpu = (f"{_number(target['measured_cpu'])} ({_verdict(target['met_cpu'])})"
               if "measured_cpu" in target else "")
        verdict = _verdict(target["met"])
        if "met_cpu" in target and target["met_cpu"] != target["met"]:
            verdict += " on the wall clock"
        rows.append(f"| {target['what']} | {target['target']} | {_number(target['measured'])} | {cpu} "
                    f"| {verdict} |")
    return rows


def _act(result: dict) -> list[str]:
    fast, exhaustive = result["act_ms"]["fast"], result["act_ms"]["exhaustive"]
    rows = ["| N | `act()` fast, ms | `act()` exhaustive, ms | exhaustive / fast |",
            "| --- | --- | --- | --- |"]
    for n in fast:
        rows.append(f"| {n} | {fast[n]:.2f} | {exhaustive[n]:.1f} | {result['act_speedup'][n]:.0f}x |")
    agree = "yes" if result["act_searches_agree"] else "**no**"
    rows.append("")
    rows.append(f"The two searches take the same command on every checked world: {agree}.")
    return rows


def _training(result: dict) -> list[str]:
    sizes = list(next(iter(result["train_iteration_s"].values())))
    rows = ["| one training iteration, median s (cache build s) | "
            + " | ".join(f"{int(size):,} instances" for size in sizes) + " |",
            "| --- |" + " --- |" * len(sizes)]
    for n, by_size in result["train_iteration_s"].items():
        cells = [f"{by_size[size]:.3f} ({result['cache_build_s'][n][size]:.2f})" for size in sizes]
        rows.append(f"| N={n} | " + " | ".join(cells) + " |")
    large = result.get("train_large")
    if large:
        rows.append("")
        rows.append(f"One N=5 iteration on {large['instances']:,} instances, in its own process: "
                    f"{large['train_iteration_s']:.2f} s ({large['train_iteration_cpu_s']:.2f} s "
                    f"CPU), peak {large['peak_rss_mb']:,.0f} MB "
                    f"({large['kb_per_instance']:.1f} KB per instance).")
    reference = result.get("reference", {}).get("act")
    if reference:
        rows.append("")
        rows.append(f"`act()` at N=5 against {result['reference']['implementation']}, in "
                    "subprocesses of the same run (ms, this one / the reference):")
        rows += ["", "| | this | reference | ratio | same command |", "| --- | --- | --- | --- | --- |"]
        for name in reference["ms"]:
            agree = reference["commands_agree"][name]
            rows.append(f"| {name} | {reference['ms'][name]:.2f} | {reference['reference_ms'][name]:.2f} "
                        f"| {reference['ratio'][name]:.2f}x | {agree['same']} of {agree['checked']} |")
    return rows


def _gym(result: dict) -> list[str]:
    single = result.get("gym", {}).get("single", {})
    if not single:
        return []
    names = {"single": "`learch-nav/complex-v0`, masked random actions",
             "do_nothing": "a Gymnasium env that does nothing", "reference": "the same env stepping "
             "whole worlds (`world.step`)", "sample_mask": "with `action_space.sample(mask=...)`"}
    rows = ["", "| Gymnasium, one env, one core | steps/s | per CPU second |", "| --- | --- | --- |"]
    for key, figures in single.items():
        rows.append(f"| {names.get(key, key)} | {figures['wall']:,.0f} | {figures['cpu']:,.0f} |")
    return rows


def _scale(scale: dict) -> list[str]:
    rows = []
    noises = sorted({key for row in scale["demonstrator"].values() for key in row["new"]})
    for noise in noises:
        rows += ["", f"{noise.replace('_', ' ')}: wall s / CPU s (peak MB) per demonstration, "
                 "median of the starts; the reference is the previous demonstrator", "",
                 "| S | agents | this | reference | reference / this (wall, CPU) |",
                 "| --- | --- | --- | --- | --- |"]
        for row in scale["demonstrator"].values():
            new, old = row["new"].get(noise), row.get("reference", {}).get(noise)
            if new is None:
                continue
            cell = f"{new['seconds']:.3f} / {new['cpu_seconds']:.3f} ({new['peak_rss_mb']:.0f})"
            if old:
                ref = f"{old['seconds']:.3f} / {old['cpu_seconds']:.3f} ({old['peak_rss_mb']:.0f})"
                ratio = (f"{old['seconds'] / new['seconds']:.1f}x, "
                         f"{old['cpu_seconds'] / new['cpu_seconds']:.1f}x")
            else:
                ref = ratio = ""
            rows.append(f"| {row['side']} | {row['agents']} | {cell} | {ref} | {ratio} |")
    return rows


def tables(result: dict, scale: dict | None, date: str) -> str:
    """The Markdown of the README's speed tables for one run."""
    machine = result["machine"]
    lines = [f"Measured on {date}, {machine['cpus']} CPUs, Python {machine['python']}, "
             f"`learch-nav bench` {result['seconds']:.0f} s, {_load(result)}; medians.", ""]
    lines += _targets(result, scale) + [""] + _act(result) + [""] + _training(result) + _gym(result)
    if scale is not None:
        lines += ["", f"`learch-nav bench --scale` ({scale['seconds']:.0f} s):"] + _scale(scale)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bench", type=Path, help="the JSON of `learch-nav bench --json`")
    parser.add_argument("--scale", type=Path, help="the JSON of `learch-nav bench --scale --json`")
    parser.add_argument("--date", required=True, help="the day of the run, as the README says it")
    args = parser.parse_args(argv)
    documents = []
    for path in [args.bench] + ([args.scale] if args.scale else []):
        try:
            documents.append(json.loads(path.read_text()))
        except FileNotFoundError:
            parser.exit(2, f"readme_tables: {path}: no such file\n")
        except (OSError, ValueError) as error:
            parser.exit(2, f"readme_tables: {path}: not a bench result ({error})\n")
    try:
        text = tables(documents[0], documents[1] if args.scale else None, args.date)
    except KeyError as error:
        parser.exit(2, f"readme_tables: a bench result without the field {error}\n")
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
