"""The "Interactive teaching" results (docs/design.md §8): ``teach`` over the bundled held-out families.

For each family the session trains on the bundled ``<family>-heldout`` world from its own
starts (the teacher's training starts) and tests after every round on that world's held-out
starts (:func:`learch.repro.beyond_worlds.validation_starts`, seed
:data:`learch.repro.beyond.HELDOUT_STARTS_SEED`) and on its held-out waypoint variant (seed
:data:`learch.repro.beyond.VARIANT_SEED`) from its first starts: never a start used to choose
anything. The budget of every session is the ticks of the first 8 whole demonstrations of that
seed (the ``demos`` protocol's). The scripted demonstrator stands in for the teacher.

``python -m learch.repro.teaching --out docs/results [--jobs K]`` writes ``teaching.md``,
``teaching_<family>.csv`` (the columns of ``teach.csv``), ``teaching_<family>.png`` and
``teaching_corrections.csv``. ``--cache DIR`` keeps each session's result (a run cut short
resumes; ``--seed`` splits a run over processes sharing the cache); ``--kept-only`` writes the
outputs of the sessions kept so far and lists the others as not run. The section's closing
analysis ("Where corrections did not help, and why") is written by
:mod:`learch.repro.teaching_analysis` from the numbers (with the diagnosis records of
:mod:`learch.repro.teaching_diagnosis` found in ``--out``'s ``teaching_diagnosis.csv``).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import functools
import io
import math
from pathlib import Path
from typing import Callable, Sequence

from learch.core.fileio import write_atomic
from learch.teach import report
from learch.teach.corrections import CorrectionSettings
from learch.teach.loop import TeachSettings, rates, whole_demo
from learch.teach.teacher import Teacher, TeacherSpec

TEACHER = TeacherSpec("smooth", 0.1)
BUDGET_DEMOS = 8
FRACTIONS = (0.25, 0.5, 1.0)


@dataclasses.dataclass(frozen=True)
class Variant:
    """One line of the comparison: a protocol with its correction handling and take-over
    length; ``families`` and ``seeds`` narrow the run for the side experiments."""

    label: str
    protocol: str
    corrections: CorrectionSettings = CorrectionSettings(goal="first", rollback=False)
    takeover_ticks: int = 12
    families: tuple[str, ...] | None = None
    seeds: int | None = None
    learners: tuple[str, ...] | None = ("paper",)
    """The learners of a side experiment (``None``: every learner of the run)."""


PAGE = CorrectionSettings(goal="first", rollback=False)
"""The page's correction handling before the roll-back (weight 25, goal ``first``): the
headline protocols, so their sessions stay those of the committed run."""
GUARDED = CorrectionSettings(goal="stretch", rollback=True)
"""Every teacher command of the stretch as the goal; a correction that does worse on the
training starts is rolled back."""
MAIN = (Variant("demos", "demos", learners=None),
        Variant("corrections", "corrections", learners=None),
        Variant("asked", "asked", learners=None))
ROLLBACK = CorrectionSettings(goal="first", rollback=True)
"""The page's correction handling with the roll-back and the goal ``first`` (a correction that
does worse on the training starts is rolled back, ``learch_app.trainer``)."""
FIX = CorrectionSettings(goal="fix", rollback=True)
"""The page's correction handling now: the goal ``fix`` (replayed from the start, the model
keeps clear of the trouble it was heading for) and the roll-back, a fix that breaks the
training starts training on while iterations last (docs/design.md §8)."""
ROLLED = (Variant("corrections rollback", "corrections", ROLLBACK, families=("traps", "corridors")),
          Variant("asked rollback", "asked", ROLLBACK, families=("traps", "corridors")),
          Variant("corrections fix", "corrections", FIX, families=("traps", "corridors")),
          Variant("asked fix", "asked", FIX, families=("traps", "corridors")))


@dataclasses.dataclass(frozen=True)
class TeachingSizes:
    name: str
    families: tuple[str, ...] = ("traps", "corridors")
    seeds: int = 3
    learners: tuple[str, ...] = ("paper", "safe")
    variants: tuple[Variant, ...] = MAIN
    max_rounds: int | None = 6
    max_ticks: int | None = 100
    heldout_starts: int = 2
    variant_starts: int = 1


REPORTED = TeachingSizes(
    "reported", variants=MAIN + ROLLED + (
        Variant("corrections guarded", "corrections", GUARDED, families=("traps",), seeds=1),
        Variant("corrections 6-tick", "corrections", takeover_ticks=6, families=("traps",),
                seeds=1),
        Variant("corrections 25-tick", "corrections", takeover_ticks=25, families=("traps",),
                seeds=1)))
"""The committed run (sizes in the section's first paragraph): both learners for the main
protocols, the paper's for the side experiments; 3 seeds of the main protocols and of the
roll-back variants, 1 of the other side experiments, 6 rounds after the seed demonstrations (the ``demos`` protocol reaches its 8
demonstrations; the others stop after 6 take-overs), 100-tick episodes."""
QUICK = TeachingSizes("quick", families=("traps",), seeds=1, learners=("paper",),
                      variants=(Variant("demos", "demos"), Variant("corrections", "corrections")),
                      max_rounds=2, max_ticks=60, heldout_starts=1, variant_starts=1)


def family_job(family: str, sizes: TeachingSizes, variant: Variant) -> dict:
    from learch.repro.beyond import HELDOUT_STARTS_SEED, VARIANT_SEED
    from learch.repro.beyond_worlds import _bundled, validation_starts, waypoint_variant_text
    from learch.teach.run import job_data, scenario_data

    world = _bundled(family)
    scenario = world.scenario
    waypoints = waypoint_variant_text(world, VARIANT_SEED)
    tests = [("held-out starts", scenario_data(scenario, world.text),
              validation_starts(scenario, sizes.heldout_starts, HELDOUT_STARTS_SEED)),
             ("held-out waypoints", {"text": waypoints, "source": f"{world.name}-waypoints",
                                     "name": f"{world.name}-waypoints"},
              list(scenario.starts[:sizes.variant_starts]))]
    settings = TeachSettings(budget=0, budget_demos=BUDGET_DEMOS, max_ticks=sizes.max_ticks,
                             max_rounds=sizes.max_rounds, corrections=variant.corrections,
                             takeover_ticks=variant.takeover_ticks)
    return job_data([scenario_data(scenario, world.text)], tests, TEACHER, settings)


def family_task(job: dict, key: tuple) -> dict:
    """One session (``key``: family, variant label, learner, seed)."""
    from learch.teach.run import session_task

    family, label, learner, seed = key
    data = job[(family, label)]
    result = session_task(data["job"], (data["protocol"], learner, seed))
    for row in result["rows"]:
        row["protocol"] = label
    return result


@functools.lru_cache(maxsize=None)
def _whole_demos(family: str, seed: int) -> tuple:
    """The first :data:`BUDGET_DEMOS` whole demonstrations of a session of ``seed``."""
    from learch.repro.beyond_worlds import _bundled

    teacher = Teacher(TEACHER, seed)
    scenarios = [_bundled(family).scenario]
    return tuple(whole_demo(teacher, scenarios, seed, i) for i in range(BUDGET_DEMOS))


def budget_of(family: str, seed: int) -> int:
    return sum(d.teacher_ticks for d in _whole_demos(family, seed))


def demo_stop_share(family: str, seeds: int) -> float:
    """The share of ``stop`` among the commands of the whole demonstrations of ``seeds``."""
    commands = [c for s in range(seeds) for d in _whole_demos(family, s) for c in d.commands]
    return sum(c == "stop" for c in commands) / len(commands) if commands else math.nan


def session_keys(sizes: TeachingSizes) -> list[tuple]:
    """(family, variant, learner, seed), seed by seed: a run cut short has every family and
    variant at its first seeds."""
    keys = [(f, v.label, learner, s) for v in sizes.variants
            for f in (v.families or sizes.families)
            for learner in (v.learners or sizes.learners) if learner in sizes.learners
            for s in range(v.seeds or sizes.seeds)]
    return sorted(keys, key=lambda k: k[3])


def _cache_path(cache: Path, key: tuple) -> Path:
    return Path(cache) / ("__".join(str(k).replace(" ", "_") for k in key) + ".json")


def run_teaching(sizes: TeachingSizes = REPORTED, jobs: int | None = None,
                 cluster: str | None = None,
                 done: Callable[[tuple], None] | None = None,
                 cache: Path | None = None, only: Sequence[str] | None = None,
                 kept_only: bool = False, seeds: Sequence[int] | None = None) -> dict:
    """Every session of ``sizes`` (``only``: the variants of these labels). With ``cache``
    each session's result is kept there as JSON and a session already kept is not run again
    (a run cut short resumes; the cache belongs to one ``sizes``). With ``kept_only`` nothing
    runs: the sessions kept so far are reported and the others listed as missing."""
    import json

    from learch.parallel import run_tasks

    keys = [k for k in session_keys(sizes) if (only is None or k[1] in only)
            and (seeds is None or kept_only or k[3] in seeds)]
    job = {(f, v.label): {"job": family_job(f, sizes, v), "protocol": v.protocol}
           for v in sizes.variants for f in (v.families or sizes.families)}
    kept = {k: json.loads(_cache_path(cache, k).read_text(encoding="utf-8"))
            for k in keys if cache is not None and _cache_path(cache, k).exists()}

    def finished(key):
        if done is not None:
            done(key)

    def store(key, results):  # as each session finishes, so a cut-short run resumes
        if cache is not None:
            Path(cache).mkdir(parents=True, exist_ok=True)
            write_atomic(_cache_path(cache, key), json.dumps(results[key]))
        return ()

    todo = [k for k in keys if k not in kept]
    missing = todo if kept_only else []
    if kept_only:
        keys, todo = [k for k in keys if k in kept], []
    for key in kept:
        finished(key)
    fresh = run_tasks(family_task, job, todo, jobs=jobs, cluster=cluster, done=finished,
                      then=store) if todo else {}
    results = {k: kept[k] if k in kept else fresh[k] for k in keys}
    seeds = max(v.seeds or sizes.seeds for v in sizes.variants)
    return {"sizes": sizes, "results": results,
            "budgets": {(f, s): budget_of(f, s) for f in sizes.families for s in range(seeds)},
            "demo_stops": {f: demo_stop_share(f, seeds) for f in sizes.families},
            "missing": missing}


def write_teaching(run: dict, out: Path) -> list[Path]:
    sizes, results = run["sizes"], run["results"]
    out = Path(out)
    written = []
    for family in sizes.families:
        rows = family_rows(results, family)
        written.append(report.write_csv(rows, out / f"teaching_{family}.csv"))
        main = [v.label for v in sizes.variants if v.families is None]
        written.append(report.plot(family_rows(results, family, main),
                                   out / f"teaching_{family}.png",
                                   title=f"{family}-heldout; the scripted demonstrator "
                                   f"(smooth, noise 0.1) stands in for the teacher"))
    corrections = [{"family": k[0], "protocol": k[1], "learner": k[2], "seed": k[3], **c}
                   for k, r in results.items() for c in r["corrections"]]
    buffer = io.StringIO()
    if corrections:
        writer = csv.DictWriter(buffer, fieldnames=list(corrections[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(corrections)
    written.append(write_atomic(out / "teaching_corrections.csv", buffer.getvalue()))
    if "diagnosis" not in run:
        from learch.repro.teaching_diagnosis import read_csv

        run = dict(run, diagnosis=read_csv(out / "teaching_diagnosis.csv"))
    written.append(write_atomic(out / "teaching.md", markdown(run, corrections)))
    return written


def _cell(value: float, digits: int = 2) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f"{value:.{digits}f}"


def _spread(values: Sequence[float], digits: int = 2) -> str:
    """``mean [min-max]`` of the values that exist, ``-`` with none."""
    values = [float(v) for v in values if not math.isnan(float(v))]
    if not values:
        return "-"
    mean = sum(values) / len(values)
    if len(values) == 1 or min(values) == max(values):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{min(values):.{digits}f}-{max(values):.{digits}f}]"


def family_rows(results: dict, family: str, labels: Sequence[str] | None = None,
                learner: str | None = None) -> list[dict]:
    return [row for k, r in results.items() if k[0] == family
            and (labels is None or k[1] in labels) and (learner is None or k[2] == learner)
            for row in r["rows"]]


def fraction_table(rows: Sequence[dict], ticks_of: dict) -> str:
    """Per protocol, learner and share of the budget: mean [range] over seeds of the last
    round within that share."""
    lines = ["| protocol | learner | share of the budget | seeds | teacher ticks | held-out "
             "success | collisions | avoidable | stuck |", "|---|---|---|---|---|---|---|---|---|"]
    for (protocol, learner), runs in _grouped(rows).items():
        for fraction in FRACTIONS:
            cells = []
            for metric, digits in (("teacher_ticks", 0), ("success_rate", 2),
                                   ("collisions", 2), ("avoidable_collisions", 2),
                                   ("stuck_rate", 2)):
                cells.append(_spread([report.value_at(c, fraction * ticks_of[s], metric)
                                      for s, c in runs], digits))
            lines.append(f"| {protocol} | {learner} | {fraction:.0%} | {len(runs)} | "
                         + " | ".join(cells) + " |")
    return "\n".join(lines)


def _grouped(rows: Sequence[dict]) -> dict:
    grouped: dict[tuple, list] = {}
    for (protocol, learner, seed), curve in report.sessions(rows).items():
        grouped.setdefault((protocol, learner), []).append((seed, curve))
    return grouped


def last_table(rows: Sequence[dict]) -> str:
    """Each session's last round: mean [range] over seeds."""
    lines = ["| protocol | learner | seeds | rounds | teacher ticks | held-out success | "
             "collisions | avoidable | stuck |", "|---|---|---|---|---|---|---|---|---|"]
    for (protocol, learner), runs in _grouped(rows).items():
        last = [c[-1] for _, c in runs]
        cells = [_spread([float(r[m]) for r in last], d) for m, d in (
            ("round", 1), ("teacher_ticks", 0), ("success_rate", 2), ("collisions", 2),
            ("avoidable_collisions", 2), ("stuck_rate", 2))]
        lines.append(f"| {protocol} | {learner} | {len(runs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def demo_regressions(rows: Sequence[dict]) -> float:
    """The share of rounds after the first whose held-out success fell or collisions rose
    against the round before (the regression rule of a correction)."""
    flags = [float(r["success_rate"]) < float(p["success_rate"])
             or float(r["collisions"]) > float(p["collisions"])
             for curve in report.sessions(rows).values() for p, r in zip(curve, curve[1:])]
    return sum(flags) / len(flags) if flags else math.nan


def stop_share(corrections: Sequence[dict]) -> float:
    """The share of ``stop`` among the teacher's commands of ``corrections``."""
    ticks = sum(int(c["teacher_ticks"]) for c in corrections)
    return sum(int(c["stops"]) for c in corrections) / ticks if ticks else math.nan


def _corrections_part(run: dict, corrections: Sequence[dict], main: list[str]) -> list[str]:
    """The fix and regression rates of the corrections, split by why they failed."""
    sizes, results = run["sizes"], run["results"]
    parts: list[str] = []
    parts += ["### Corrections: fix and regression rates", "",
              "| family | protocol | learner | corrections | fix rate | regression rate | "
              "goal held | rolled back | stop share of the teacher's commands | median retrain s |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    order = {v.label: i for i, v in enumerate(sizes.variants)}
    groups = sorted({(c["family"], c["protocol"], c["learner"]) for c in corrections},
                    key=lambda g: (g[0], order.get(g[1], 99), g[2]))
    for group in groups:
        mine = [c for c in corrections if (c["family"], c["protocol"], c["learner"]) == group]
        r = rates(mine)
        seconds = sorted(c["retrain_s"] for c in mine)
        parts.append(f"| {' | '.join(group)} | {r['corrections']} | {_cell(r['fix_rate'])} | "
                     f"{_cell(r['regression_rate'])} | "
                     f"{sum(bool(c['held']) for c in mine)} | "
                     f"{sum(bool(c['rolled_back']) for c in mine)} | "
                     f"{_cell(stop_share(mine))} | "
                     f"{_cell(seconds[len(seconds) // 2], 1)} |")
    parts += ["", "Why corrections did not fix or did regress: the same corrections split by "
              "whether the retrained model took the teacher's command(s) at the take-over "
              "(the goal held) or the goal was given up after its iterations, and by the "
              "teacher's first command:", "",
              "| family | protocol | split | corrections | fix rate | regression rate |",
              "|---|---|---|---|---|---|"]
    for family, protocol, learner in groups:
        mine = [c for c in corrections
                if (c["family"], c["protocol"], c["learner"]) == (family, protocol, learner)]
        splits = [("goal held", [c for c in mine if c["held"]]),
                  ("goal given up", [c for c in mine if not c["held"]]),
                  ("first command stop", [c for c in mine if c["first_command"] == "stop"]),
                  ("first command a move", [c for c in mine if c["first_command"] != "stop"])]
        for name, part in splits:
            if part:
                r = rates(part)
                parts.append(f"| {family} | {protocol} | {name} | {r['corrections']} | "
                             f"{_cell(r['fix_rate'])} | {_cell(r['regression_rate'])} |")
    parts += ["", "For comparison, the same regression rule applied to the `demos` protocol of "
              "the paper's learner: the share of its rounds (one whole demonstration each) "
              "after which held-out success fell or collisions rose against the round before: "
              + ", ".join(f"{f} "
                          f"{_cell(demo_regressions(family_rows(results, f, ['demos'], 'paper')))}"
                          for f in sizes.families) + "."]
    total = rates([c for c in corrections if c["protocol"] in main])
    parts += ["", f"Main protocols, all corrections: {total['corrections']}, fix rate "
              f"{_cell(total['fix_rate'])} (target >= 0.9), regression rate "
              f"{_cell(total['regression_rate'])} (target <= 0.05). Share of `stop` among "
              "the commands of the whole demonstrations: "
              + ", ".join(f"{f} {_cell(run['demo_stops'][f])}" for f in sizes.families) + ".",
              ""]
    return parts


def _help_part(results: dict) -> list[str]:
    """The help signal of the ``asked`` sessions on their held-out tests (none without)."""
    parts: list[str] = []
    helps = [r["help"] for r in results.values() if r.get("help")]
    if helps:
        summed = {k: sum(h[k] for h in helps) for k in helps[0]}
        precision = summed["true_requests"] / summed["requests"] if summed["requests"] else math.nan
        recall = summed["caught"] / summed["events"] if summed["events"] else math.nan
        false50 = 50 * (summed["requests"] - summed["true_requests"]) / summed["ticks"] \
            if summed["ticks"] else math.nan
        parts += ["### The help signal of the `asked` sessions", "",
                  f"The last model of every `asked` session, on its held-out tests, with the "
                  f"thresholds chosen on validation (help_signal.md): "
                  f"{summed['requests']} requests in {summed['ticks']} ticks, precision "
                  f"{_cell(precision)}, recall {_cell(recall)} of {summed['events']} trouble "
                  f"events (target >= 0.8), {_cell(false50)} false requests per 50 ticks "
                  "(target <= 1).", ""]
    return parts


def markdown(run: dict, corrections: Sequence[dict]) -> str:
    sizes, results = run["sizes"], run["results"]
    main = [v.label for v in sizes.variants if v.families is None]
    side = [v for v in sizes.variants if v.families is not None]
    parts = ["## Interactive teaching", "",
             "**The scripted demonstrator (smooth, noise 0.1) stands in for the human teacher "
             "in every figure of this section.** "
             f"{sizes.name} sizes: families {', '.join(sizes.families)} (the bundled "
             "`<family>-heldout` worlds, taught from their own starts), seeds "
             f"0..{sizes.seeds - 1} for {', '.join(main)}, learners "
             f"{', '.join(sizes.learners)} at N=5; budget per session: the ticks of that "
             f"seed's first {BUDGET_DEMOS} whole demonstrations; at most {sizes.max_rounds} "
             "rounds after the 2 seed demonstrations (so `demos` reaches its 8 demonstrations "
             "and the take-over protocols stop after at most "
             f"{sizes.max_rounds} take-overs); episodes cut at {sizes.max_ticks} ticks; "
             f"held-out tests after every round: {sizes.heldout_starts} held-out starts of the "
             f"world and its held-out waypoint variant from {sizes.variant_starts} start(s), "
             "never a start used to choose anything. Take-overs last 12 teacher commands "
             "unless the protocol's name says otherwise; corrections join with weight 25 and "
             "the goal of the teacher's first command, without roll-back, unless marked "
             "`rollback` (rolled back when the training starts do worse), `fix` (the page's "
             "Correct now: the goal `fix`, replayed from the start the model keeps clear of "
             "the trouble it was heading for, and the roll-back, a fix that breaks the "
             "training starts training on while iterations last) or `guarded` (goal: every "
             "teacher command of the stretch, and roll-back). Side experiments use the "
             "paper's learner. "
             "Ranges are [min-max] over seeds.", "",
             "Generated by `python -m learch.repro.teaching --out docs/results`.", ""]
    if run.get("missing"):
        parts += ["**Not run** (the time of this run ran out before them): "
                  + ", ".join(f"{k[0]} {k[1]} {k[2]} seed {k[3]}" for k in run["missing"])
                  + ". The tables below hold the sessions that finished (the `seeds` "
                  "columns count them).", ""]
    for family in sizes.families:
        rows = family_rows(results, family, main)
        ticks_of = {s: run["budgets"][(family, s)] for s in range(sizes.seeds)}
        parts += [f"### {family}-heldout", "",
                  f"![learning curves](teaching_{family}.png)", "",
                  "Budget (teacher ticks of 8 demonstrations) per seed: "
                  + ", ".join(f"{s}: {t}" for s, t in ticks_of.items())
                  + ". Each session's last round within the share of its budget (`-`: the "
                  "seed demonstrations alone cost more than the share):", "",
                  fraction_table(rows, ticks_of), ""]
    if side:
        parts += ["### Side experiments: the take-over length, the roll-back and the guard", ""]
        for family in sorted({f for v in side for f in v.families}):
            labels = [v.label for v in sizes.variants if family in (v.families or sizes.families)]
            parts += [f"{family}-heldout, each session's last round:", "",
                      last_table(family_rows(results, family, labels)), ""]
    parts += _corrections_part(run, corrections, main)
    parts += _help_part(results)
    from learch.repro.teaching_analysis import analysis

    parts += analysis(run, corrections, main, run.get("diagnosis"))
    return "\n".join(parts)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m learch.repro.teaching")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--cache", type=Path, default=None,
                        help="keep each session's result here; kept sessions are not rerun")
    parser.add_argument("--only", nargs="+", default=None, metavar="LABEL",
                        help="run only these protocols (labels of the variants)")
    parser.add_argument("--seed", type=int, nargs="+", default=None,
                        help="run only the sessions of these seeds (several processes can "
                        "share one --cache)")
    parser.add_argument("--kept-only", action="store_true",
                        help="run nothing: write the outputs of the sessions kept in --cache")
    parser.add_argument("--no-write", action="store_true",
                        help="run (into --cache) without writing the outputs")
    args = parser.parse_args(argv)
    from tqdm import tqdm

    sizes = QUICK if args.quick else REPORTED
    total = len([k for k in session_keys(sizes) if (args.only is None or k[1] in args.only)
                 and (args.seed is None or k[3] in args.seed)])
    with tqdm(total=total, desc="teaching", unit="session") as bar:
        run = run_teaching(sizes, jobs=args.jobs, done=lambda key: bar.update(1),
                           cache=args.cache, only=args.only, kept_only=args.kept_only,
                           seeds=args.seed)
    if args.no_write:
        return 0
    for path in write_teaching(run, args.out):
        print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())


__all__ = ["GUARDED", "MAIN", "PAGE", "QUICK", "REPORTED", "TeachingSizes", "Variant", "markdown", "run_teaching", "write_teaching"]
