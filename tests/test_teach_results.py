"""The "Interactive teaching" results (learch.repro.teaching): the tables read the sessions
right, the scripted teacher is named, and a run cut short resumes from its cache."""

from __future__ import annotations

from learch.repro import teaching
from learch.repro.teaching import TeachingSizes, Variant, markdown, run_teaching


def _rows(label, seed, points):
    return [{"protocol": label, "learner": "paper", "seed": seed, "round": r,
             "teacher_ticks": t, "success_rate": s, "collisions": c,
             "avoidable_collisions": c, "stuck_rate": 0.0, "direction_changes": 0.0}
            for r, (t, s, c) in enumerate(points)]


SIZES = TeachingSizes("test", families=("traps",), seeds=2,
                      variants=(Variant("demos", "demos"), Variant("corrections", "corrections")))


def _run():
    correction = {"round": 1, "takeover": 3, "handback": 15, "reason": "chosen",
                  "teacher_ticks": 12, "fixed": True, "regressed": False, "held": True,
                  "rolled_back": False, "retrain_s": 1.0, "iterations": 10,
                  "first_command": "stop", "stops": 6}
    results = {
        ("traps", "demos", "paper", 0): {"rows": _rows("demos", 0, [(80, 0.0, 2.0), (160, 1.0, 0.0)]),
                                         "corrections": [], "help": None},
        ("traps", "demos", "paper", 1): {"rows": _rows("demos", 1, [(80, 0.5, 1.0), (160, 0.5, 1.0)]),
                                         "corrections": [], "help": None},
        ("traps", "corrections", "paper", 0): {
            "rows": _rows("corrections", 0, [(80, 0.0, 2.0), (92, 0.0, 3.0)]),
            "corrections": [correction], "help": None},
        ("traps", "corrections", "paper", 1): {
            "rows": _rows("corrections", 1, [(80, 0.5, 1.0), (92, 0.5, 1.0)]),
            "corrections": [dict(correction, fixed=False, regressed=True)], "help": None},
    }
    return {"sizes": SIZES, "results": results, "budgets": {("traps", 0): 160, ("traps", 1): 160},
            "demo_stops": {"traps": 0.1}}


def test_tables_read_the_sessions_with_their_range_over_seeds():
    run = _run()
    corrections = [{"family": k[0], "protocol": k[1], "learner": k[2], "seed": k[3], **c}
                   for k, r in run["results"].items() for c in r["corrections"]]
    text = markdown(run, corrections)
    assert "scripted demonstrator (smooth, noise 0.1) stands in for the human teacher" in text
    lines = text.splitlines()
    # 25% of 160 ticks is below the 80 ticks of the seed demonstrations: nothing to read
    assert "| demos | paper | 25% | 2 | - | - | - | - | - |" in lines
    assert "| demos | paper | 100% | 2 | 160 | 0.75 [0.50-1.00] | 0.50 [0.00-1.00] | " \
        "0.50 [0.00-1.00] | 0.00 |" in lines
    assert "| traps | corrections | paper | 2 | 0.50 | 0.50 | 2 | 0 | 0.50 | 1.0 |" in lines


def test_a_run_cut_short_resumes_from_its_cache(monkeypatch, tmp_path):
    monkeypatch.setattr(teaching, "family_job", lambda family, sizes, variant: {})
    monkeypatch.setattr(teaching, "budget_of", lambda family, seed: 100)
    monkeypatch.setattr(teaching, "demo_stop_share", lambda family, seeds: 0.0)
    calls = []

    def task(job, key):
        calls.append(key)
        return {"rows": _rows(key[1], key[3], [(80, 0.0, 0.0)]), "corrections": [],
                "help": None}

    monkeypatch.setattr(teaching, "family_task", task)
    first = run_teaching(SIZES, cache=tmp_path, only=["demos"])
    assert len(calls) == 2 and len(list(tmp_path.glob("*.json"))) == 2

    def broken(job, key):
        if key[1] == "demos":
            raise AssertionError("a kept session ran again")
        return task(job, key)

    monkeypatch.setattr(teaching, "family_task", broken)
    second = run_teaching(SIZES, cache=tmp_path)
    assert len(calls) == 4
    assert [k for k in second["results"]] == teaching.session_keys(SIZES)
    assert second["results"][("traps", "demos", "paper", 0)] == \
        first["results"][("traps", "demos", "paper", 0)]


def test_every_session_key_is_a_reported_variant():
    keys = teaching.session_keys(teaching.REPORTED)
    assert {k[1] for k in keys} == {v.label for v in teaching.REPORTED.variants}
    assert all(k[0] == "traps" for k in keys
               if k[1].startswith("corrections ") and not k[1].endswith(("rollback", "fix")))
    # both learners in the main protocols, the paper's in the side experiments
    assert {k[2] for k in keys if k[1] == "asked"} == {"paper", "safe"}
    assert {k[2] for k in keys if k[1] not in ("demos", "corrections", "asked")} == {"paper"}


def test_the_regression_rule_on_whole_demonstrations():
    rows = _rows("demos", 0, [(80, 0.5, 1.0), (120, 0.0, 1.0), (160, 1.0, 0.0), (200, 1.0, 2.0)])
    # round 1: success fell; round 2: better; round 3: collisions rose
    assert teaching.demo_regressions(rows) == 2 / 3


def test_the_analysis_is_written_from_the_numbers():
    run = _run()
    corrections = [{"family": k[0], "protocol": k[1], "learner": k[2], "seed": k[3], **c}
                   for k, r in run["results"].items() for c in r["corrections"]]
    diagnosis = [{"variant": "page", "held": "True", "fixed": "False", "regressed": "True",
                  "old_before": "0.2", "old_after": "0.3", "new_before": "0.5",
                  "new_after": "0.25", "identical": "1", "instances": "8", "eta": "0.1"},
                 {"variant": "w1", "held": "False", "fixed": "False", "regressed": "False",
                  "old_before": "nan", "old_after": "0.2", "new_before": "nan",
                  "new_after": "0.5", "identical": "0", "instances": "8", "eta": "0.1"}]
    text = markdown(dict(run, diagnosis=diagnosis), corrections)
    analysis = text.split("### Where corrections did not help, and why", 1)[1]
    # demos at 100% of the 160-tick budget: seeds at 1.0 and 0.5
    assert "8 whole demonstrations left held-out success at 0.75" in analysis
    # corrections (92 ticks) against demos at the same ticks (seed 0: 0.0, seed 1: 0.5)
    assert "reached 0.25 (stuck 0.00) with 92 teacher ticks, and matched `demos` at the " \
           "same ticks (0.25)" in analysis
    assert "fix rate 0.50 (target 0.9), regression rate 0.50 (target 0.05)" in analysis
    assert "held in 2 of 2" in analysis
    assert "0.200 before and 0.300 after" in analysis and "1 of 8" in analysis
    assert "*weight 1* (against the headline handling: weight 25, refinement auto, goal " \
           "first): goal held 0 of 1 (page 1), fixed 0 (page 0), regressed 0 (page 1)" in analysis
    changed = dict(run)
    changed["results"] = dict(run["results"])
    changed["results"][("traps", "demos", "paper", 1)] = {
        "rows": _rows("demos", 1, [(80, 0.5, 1.0), (160, 0.0, 1.0)]), "corrections": [],
        "help": None}
    assert "left held-out success at 0.50" in markdown(changed, corrections)
