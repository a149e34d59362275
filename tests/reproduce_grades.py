"""The verdict each claim of ``reproduce`` should have, graded again from the numbers of its
CSV (and, where no CSV holds them, of its evidence sentence), by the rules the claims state,
written here apart from :mod:`learch.repro.claims`: ``RESULTS.md`` must say what the numbers
say. Used by tests/test_reproduce.py on the committed results and on a quick run.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

from learch.core.scenario import load_scenario
from learch.core.world import initial_world, step
from learch.repro.claims import AGREEMENT, NEAR_CHANCE, SIMILAR_RANGE
from learch.repro.settings import FEATURE_SETS_FIG7, HUMAN_NOISE
from learch.repro.verdicts import NOT_REPRODUCED, PARTLY, REPRODUCED


def grade(*checks: bool) -> str:
    return REPRODUCED if all(checks) else PARTLY if any(checks) else NOT_REPRODUCED


def rows(out: Path, name: str) -> list[dict]:
    with open(out / f"{name}.csv", newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def written_claims(out: Path) -> dict[str, tuple[str, str]]:
    """``key -> (verdict, evidence)`` as RESULTS.md writes them."""
    found = {}
    for line in (out / "RESULTS.md").read_text(encoding="utf-8").splitlines():
        match = re.match(r"- \*\*[^`]*`([a-z-]+)`: ([a-z ]+)\.\*\* (.*)$", line)
        if match:
            found[match[1]] = (match[2], match[3].split(" Here: ", 1)[1].split(" *Analysis:*")[0])
    return found


def _finals(out: Path, name: str) -> dict[str, float]:
    finals = {}
    for row in rows(out, name):
        finals[row["run"]] = float(row["error_without_loss"])  # the last row of each run wins
    return finals


def why_refinement(out: Path, evidence: str) -> str:
    run = [r for r in rows(out, "fig1_refinement_need") if r["run"] == "original LEARCH"]
    errors = [float(r["classifier_error"]) for r in run if r["classifier_error"] not in ("", "nan")]
    errors = [e for e in errors if not math.isnan(e)]
    falls = float(run[-1]["error_with_loss"]) <= float(run[0]["error_with_loss"])
    return grade(falls, max(errors, default=math.nan) >= NEAR_CHANCE)


def refinement(out: Path, evidence: str) -> str:
    # Per noise level: "<a> of <n> with refinement vs <b> of <n> without" (setting 3 vs 2).
    pairs = re.findall(r"(\d+) of \d+ with refinement vs (\d+) of \d+ without", evidence)
    assert len(pairs) == 2, evidence
    consistent, human = (int(a) < int(b) for a, b in pairs)
    return REPRODUCED if consistent and human else PARTLY if consistent or human else NOT_REPRODUCED


def perception_only_stuck(out: Path, evidence: str) -> str:
    match = re.search(r"setting 1 learns stop in (\d+) of \d+ cells and reaches the goal from "
                      r"(\d+)% of the starts \((\d+)% stuck\); settings 2 and 3 from (\d+)% and "
                      r"(\d+)%", evidence)
    assert match, evidence
    stops, success_1, stuck_1, success_2, success_3 = map(int, match.groups())
    learned = [r for r in rows(out, "fig2_policies")
               if r["setting"] == "1" and float(r["noise"]) == HUMAN_NOISE]
    assert stops == sum(r["command"] == "stop" for r in learned)  # the CSV's policy map
    return grade(stops > 0 and stuck_1 > 0, min(success_2, success_3) > success_1)


def gateway(out: Path, key: str) -> str:
    name = {"gateway-yield": "fig4_gateway_yield", "gateway-cut-in": "fig5_gateway_cut_in"}[key]
    table = rows(out, name)
    learned = [r for r in table if r["policy"] == "learned"]
    demo = [r for r in table if r["policy"].startswith("demonstrator")]
    world = initial_world(load_scenario(key), (int(learned[0]["robot_x"]), int(learned[0]["robot_y"])))
    for row in learned[1:]:  # replayed: the CSV's positions and collisions are the episode's
        world = step(world, row["command"])
        assert (world.robot, world.collisions) == \
            ((int(row["robot_x"]), int(row["robot_y"])), int(row["collisions"])), row
    passed = world.done and world.collisions == 0
    agree = sum(a["command"] == b["command"] for a, b in zip(learned[1:], demo[1:]))
    return grade(passed, agree >= AGREEMENT * (len(demo) - 1))


def goal_features(out: Path, evidence: str) -> str:
    finals = _finals(out, "fig7_feature_sets")
    perception, control, goal = (finals[k] for k in FEATURE_SETS_FIG7)
    return grade(goal < control, goal < perception, control <= perception)


def steps_similar(out: Path, evidence: str) -> str:
    finals = _finals(out, "fig10_steps")
    others = [v for k, v in finals.items() if k != "N=1"]
    return grade(max(finals.values()) - min(finals.values()) <= SIMILAR_RANGE,
                 bool(others) and finals["N=1"] >= max(others))


def _pooled(table: list[dict], policy: str, field: str, test: str | None = None) -> float:
    chosen = [r for r in table if r["policy"] == policy and test in (None, r["test"])]
    if field == "turns_per_move":
        return _pooled(table, policy, "direction_changes", test) / max(
            _pooled(table, policy, "moves", test), 1e-9)
    episodes = sum(int(r["episodes"]) for r in chosen)
    return sum(float(r[field]) * int(r["episodes"]) for r in chosen) / max(episodes, 1)


def _n5_below_n1(out: Path, field: str, focus: str | None) -> str:
    table = rows(out, "test_behaviour")
    steps = sorted({int(r["policy"].split("=")[1]) for r in table if r["policy"].startswith("LEARCH N=")})
    low, high = f"LEARCH N={steps[0]}", f"LEARCH N={steps[-1]}"
    checks = [_pooled(table, high, field) < _pooled(table, low, field)]
    if focus:
        checks.append(_pooled(table, high, field, focus) < _pooled(table, low, field, focus))
    return grade(*checks)


GRADERS = {
    "why-refinement": why_refinement,
    "refinement": refinement,
    "perception-only-stuck": perception_only_stuck,
    "gateway-yield": lambda out, evidence: gateway(out, "gateway-yield"),
    "gateway-cut-in": lambda out, evidence: gateway(out, "gateway-cut-in"),
    "goal-features": goal_features,
    "steps-similar": steps_similar,
    "turns-less": lambda out, evidence: _n5_below_n1(out, "turns_per_move", "smooth-turn"),
    "trapped-less": lambda out, evidence: _n5_below_n1(out, "stuck_rate", "trap"),
    "collides-less": lambda out, evidence: _n5_below_n1(out, "collisions", None),
}


def regraded(out: Path) -> dict[str, tuple[str, str]]:
    """``key -> (verdict written, verdict of the numbers)`` for every claim of the run in ``out``."""
    written = written_claims(out)
    assert set(written) == set(GRADERS), sorted(written)
    return {key: (verdict, GRADERS[key](out, evidence)) for key, (verdict, evidence) in written.items()}
