"""The "Beyond the paper" experiment (docs/design.md §7): its worlds, configs, rows and verdicts."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest

from learch.core.scenario import load_scenario
from learch.core.world import initial_world
from learch.repro import beyond
from learch.policies import Adaptive, PolicyKind, PolicySpec
from learch.repro.beyond_policies import ConfigError, as_spec, config_steps, make_policy
from learch.repro.beyond_worlds import (
    HELDOUT_WORLD_SEED,
    expert_solves,
    heldout_worlds,
    training_worlds,
    validation_starts,
    waypoint_variant,
)
from learch.repro.families import FAMILIES

ROOT = Path(__file__).resolve().parent.parent
TINY = "learch:1,n_iter=3"
CANDIDATES = {"tiny": TINY, "tiny-geodesic": TINY + ",feature_set=window+control+goal-geodesic"}
METRIC_KEYS = {column for column, _ in beyond.METRICS}


@pytest.fixture(scope="module")
def validation_rows():
    return beyond.validation_candidates(CANDIDATES, beyond.QUICK)


def test_quick_validation_rows_have_every_candidate_family_and_metric(validation_rows):
    keys = {"candidate", "N", "family", "episodes"} | METRIC_KEYS
    assert [(r["candidate"], r["family"]) for r in validation_rows] == [
        (c, f) for c in CANDIDATES for f in (*FAMILIES, beyond.ALL)]
    for row in validation_rows:
        assert set(row) == keys
        assert row["N"] == 1
        assert all(math.isfinite(row[k]) for k in METRIC_KEYS)
        assert 0 <= row["success_rate"] <= 1 and 0 <= row["stuck_rate"] <= 1
        assert 0 <= row["avoidable_collisions"] <= row["collisions"]
        assert 0 < row["ticks"] <= beyond.QUICK.max_ticks
    by = {(r["candidate"], r["family"]): r for r in validation_rows}
    per_world = beyond.QUICK.validation_starts * beyond.QUICK.worlds
    assert by[("tiny", "traps")]["episodes"] == per_world
    assert by[("tiny", beyond.ALL)]["episodes"] == per_world * len(FAMILIES)
    pooled = sum(by[("tiny", f)]["ticks"] for f in FAMILIES) / len(FAMILIES)
    assert by[("tiny", beyond.ALL)]["ticks"] == pytest.approx(pooled)


def test_validation_starts_avoid_starts_and_waypoints_and_are_seeded():
    for world in training_worlds(1):
        scenario = world.scenario
        starts = validation_starts(scenario, 4, seed=1)
        assert len(starts) == 4 and len(set(starts)) == 4
        assert not set(starts) & set(scenario.starts)
        assert not set(starts) & set(scenario.waypoints)
        assert not set(starts) & {spec.start for spec in scenario.agents}
        assert all(scenario.is_free(s) for s in starts)
        assert expert_solves(scenario, starts)
        assert validation_starts(scenario, 4, seed=1) == starts
        assert validation_starts(scenario, 4, seed=2) != starts


def test_heldout_waypoint_variant_has_new_waypoints_and_is_solvable():
    world = heldout_worlds(0, ("corridors",))[0]
    assert world.name == "corridors-heldout"
    variant = waypoint_variant(world, seed=3)
    original = world.scenario
    assert variant.name == "corridors-heldout-waypoints"
    assert len(variant.waypoints) == len(original.waypoints)
    assert not set(variant.waypoints) & set(original.waypoints)
    assert variant.starts == original.starts
    assert (variant.obstacles == original.obstacles).all() and variant.agents == original.agents
    assert expert_solves(variant, variant.starts)
    assert waypoint_variant(world, seed=3).waypoints == variant.waypoints


def test_heldout_worlds_are_bundled_from_their_own_seed():
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "make_heldout_worlds.py"),
                             "--check"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert HELDOUT_WORLD_SEED not in range(0, 200)
    for family in FAMILIES:
        scenario = load_scenario(f"{family}-heldout")
        assert expert_solves(scenario, scenario.starts)


def test_unknown_config_key_is_a_clear_error():
    with pytest.raises(ConfigError, match=r"bad: policy 'learch:1,n_itr=3': learch: n_itr: "
                       "not a learner option"):
        beyond.validation_candidates({"ok": TINY, "bad": "learch:1,n_itr=3"}, beyond.QUICK)
    with pytest.raises(ConfigError, match="unknown kind 'oracle'"):
        as_spec("oracle", "x")
    with pytest.raises(ConfigError, match="x: expected a policy spec or its label, got dict"):
        as_spec({"policy": "demonstrator"}, "x")
    assert as_spec("demonstrator:lining", "x") == PolicySpec(PolicyKind.DEMONSTRATOR,
                                                             style="lining")


def test_config_steps_and_buildable():
    assert config_steps(as_spec("learch:1")) == 1 and config_steps(as_spec("learch:5")) == 5
    assert config_steps(as_spec("adaptive:1/5")) == "adaptive"
    assert config_steps(as_spec("demonstrator")) is None
    ok, skipped = beyond.buildable({"tiny": TINY, "typo": "learch:2,n_stepz=2"})
    assert list(ok) == ["tiny"] and "n_stepz" in skipped["typo"]
    assert set(beyond.buildable(beyond.POLICIES)[0]) == set(beyond.POLICIES)


def test_adaptive_config_builds_one_model_per_step_count():
    world = training_worlds(1, ("traps",))[0]
    demos = beyond.expert_demos(world.scenario, 2)
    policy = make_policy("adaptive:1/2,patience=3,n_iter=2", demos, "adaptive")
    assert isinstance(policy, Adaptive) and sorted(policy.models) == [1, 2]
    assert (policy.escape, policy.patience, policy.safety) == ("progress", 3, None)
    assert [m.n_steps for m in policy.models.values()] == [1, 2]
    assert all(m.n_iter == 2 for m in policy.models.values())
    assert policy.act(initial_world(world.scenario)) in world.scenario.commands


def test_heldout_table_has_every_test_and_the_reference():
    sizes = dataclasses.replace(beyond.QUICK, heldout_worlds=0, families=("traps",), demos=2,
                                heldout_starts=1, max_ticks=40)
    rows = beyond.heldout_table({"tiny": "learch:1,n_iter=1"}, sizes)
    assert [(r["policy"], r["test"], r["family"]) for r in rows] == [
        (p, t, f) for p in ("tiny", beyond.REFERENCE) for t in beyond.TESTS
        for f in ("traps", beyond.ALL)]
    reference = [r for r in rows if r["policy"] == beyond.REFERENCE]
    assert all(r["collisions"] == 0 and r["success_rate"] == 1 for r in reference)
    assert all(r["N"] is None for r in reference)
    text = beyond.markdown(heldout=rows, sizes=sizes)
    assert "| tiny | 1 | held-out waypoints | traps |" in text


def test_trap_verdict_reads_its_numbers():
    sizes = dataclasses.replace(beyond.QUICK, heldout_worlds=0, trap_few_demos=1, max_ticks=30)
    verdict = beyond.trap_verdict("few", sizes, learner=as_spec("learch:1,off,n_iter=1"))
    one, five = verdict.rows
    assert (one["N"], five["N"]) == (1, 5) and one["episodes"] == five["episodes"] > 0
    assert verdict.holds == (five["stuck_rate"] < one["stuck_rate"])
    assert f"N=5 is stuck in {five['stuck_rate']:.0%}" in verdict.verdict
    assert ("the claim holds" in verdict.verdict) == verdict.holds
    with pytest.raises(ValueError, match="unknown regime"):
        beyond.trap_verdict("many", sizes)


def test_trap_words_cover_each_outcome():
    def rows(a, b):
        base = {"episodes": 4, "success_rate": 0.5, "collisions": 1.0}
        return [{**base, "stuck_rate": a}, {**base, "stuck_rate": b}]

    assert beyond._trap_words("few", "d", rows(0.5, 0.25))[0] is True
    assert "neither N is trapped" in beyond._trap_words("few", "d", rows(0, 0))[1]
    assert "as often as" in beyond._trap_words("few", "d", rows(0.5, 0.5))[1]
    assert "more often" in beyond._trap_words("few", "d", rows(0.25, 0.5))[1]


def test_markdown_tables(validation_rows):
    text = beyond.markdown(validation=validation_rows, sizes=beyond.QUICK)
    lines = text.splitlines()
    header = next(line for line in lines if line.startswith("| candidate"))
    assert header.split(" | ")[3:6] == ["success", "collisions", "avoidable"]
    assert sum(line.startswith("| tiny |") for line in lines) == len(FAMILIES) + 1


def test_validation_waypoints_are_variants_of_training_worlds_of_their_own_seeds():
    (world,) = training_worlds(1, ("corridors",))
    variants = beyond.validation_variants(world, 2)
    assert [v.name for v in variants] == ["corridors-0-waypoints"] * 2
    first, second = (set(v.waypoints) for v in variants)
    assert first != second and not first & set(world.scenario.waypoints)
    assert all(expert_solves(v, v.starts) for v in variants)
    heldout_seeded = waypoint_variant(world, beyond.VARIANT_SEED).waypoints
    assert all(v.waypoints != heldout_seeded for v in variants)
    assert [v.waypoints for v in beyond.validation_variants(world, 2)] == [
        v.waypoints for v in variants]
    assert beyond.validation_variants(world, 0) == []


def test_validation_tables_score_starts_and_waypoints_with_the_reference_last():
    sizes = dataclasses.replace(beyond.QUICK, families=("traps",), demos=2, validation_starts=1,
                                validation_variants=1, max_ticks=40)
    configs = {"tiny": "learch:1,n_iter=1"}
    starts, waypoints = beyond.validation_tables(configs, sizes)
    expected = [(c, f) for c in ("tiny", beyond.REFERENCE) for f in ("traps", beyond.ALL)]
    assert [(r["candidate"], r["family"]) for r in starts] == expected
    assert [(r["candidate"], r["family"]) for r in waypoints] == expected
    assert starts[:2] == beyond.validation_candidates(configs, sizes)
    (world,) = training_worlds(1, ("traps",))
    (variant,) = beyond.validation_variants(world, 1)
    assert waypoints[0]["episodes"] == len(variant.starts)
    assert all(r["success_rate"] == 1 and r["collisions"] == 0 for r in waypoints[2:])
    text = beyond.markdown(starts, sizes=sizes, validation_waypoints=waypoints)
    assert "### Validation (training worlds, validation waypoints)" in text
    assert sum(line.startswith("| tiny |") for line in text.splitlines()) == 4


def test_write_beyond_writes_every_table(tmp_path):
    from learch.repro.beyond_run import TABLES, write_beyond

    tables = {name: [{"policy": name, "success_rate": 1.0}] for name in TABLES}
    written = write_beyond(tables, tmp_path)
    assert [p.name for p in written] == [f"beyond_{name}.csv" for name in TABLES]
    assert "beyond_validation_waypoints.csv" in {p.name for p in written}
    assert (tmp_path / "beyond_validation_waypoints.csv").read_text() == (
        "policy,success_rate\nvalidation_waypoints,1.0\n")


def test_the_progress_candidate_is_validated_and_held_out():
    from learch.repro.beyond_run import CANDIDATES, HELDOUT_POLICIES, PROGRESS

    from learch.policies import SAFE, SAFE_ADAPTIVE

    spec = CANDIDATES[PROGRESS]
    assert (spec.rule, spec.patience, spec.horizons) == ("progress", 2, (1, 5))
    assert spec == SAFE_ADAPTIVE and spec in HELDOUT_POLICIES.values()
    assert SAFE in CANDIDATES.values() and SAFE in HELDOUT_POLICIES.values()
