"""The saved demonstrations as data (issue 18 item 6): per-episode figures, the interquartile
outlier rule, sorting, a label stored in the file, Trim (learch_app.episodes_table,
learch.demos.record.trimmed, learch_app.store). Fake learners, no browser."""

from __future__ import annotations

import dataclasses

import pytest

from app_fakes import SCENARIO, expert_app_state, fake_trainer
from waiting import wait_for

from learch_app import episodes_table as table
from learch_app.errors import AppError
from learch_app.store import AppState
from learch.core.scenario import load_scenario
from learch.core.world import initial_world, rollout
from learch.demos import files as demos_io
from learch.demos.record import Demonstration, trimmed
from learch.evaluation.episodes import longest_stall, stall_ticks
from learch.expert.demonstrator import Demonstrator


@pytest.fixture
def state(tmp_path):
    yield from expert_app_state(tmp_path)


def human(scenario, commands, **fields) -> Demonstration:
    return Demonstration(scenario, scenario.starts[0], tuple(commands), created="2026-01-01T00:00:00+00:00",
                         **fields)


def test_stall_ticks_add_up_every_tick_without_progress():
    scenario = load_scenario(SCENARIO)
    worlds = rollout(initial_world(scenario), ("stop", "stop", "up", "stop", "up"))
    # tick 1, 2: waiting; tick 3: a new cell; tick 4: waiting; tick 5: a new cell
    assert stall_ticks(worlds) == 3 and longest_stall(worlds) == 2


def test_a_row_holds_the_evaluations_figures_of_the_replay():
    scenario = load_scenario(SCENARIO)
    expert = Demonstrator().demonstrate(scenario, seed=0)
    row = table.row_of("a.yaml", expert)
    assert (row.scenario, row.source, row.start) == (SCENARIO, expert.source, tuple(expert.start))
    assert row.length == len(expert.commands) and row.outcome == "success"
    waiting = human(scenario, ("stop",) * 4)
    row = table.row_of("b.yaml", waiting)
    assert (row.length, row.outcome, row.stalls, row.turns) == (4, "unfinished", 4, 0)
    assert row.collisions >= row.avoidable >= 0


def rows_of(lengths, stalls, scenario=SCENARIO):
    return [table.Row(name=f"{i:02d}.yaml", scenario=scenario, source="human", start=(0, 0),
                      length=length, outcome="success", collisions=0, avoidable=0,
                      stalls=stall, turns=0, demonstrated=(0, length))
            for i, (length, stall) in enumerate(zip(lengths, stalls))]


def test_the_interquartile_rule_flags_a_long_episode_and_a_stalling_one():
    rows = table.outliers(rows_of([10, 11, 12, 11, 10, 40], [0, 1, 0, 1, 9, 1]))
    flags = {row.name: row.flags for row in rows}
    assert flags["05.yaml"] == ("length",) and flags["04.yaml"] == ("stalls",)
    assert all(not flags[f"0{i}.yaml"] for i in range(4))
    low, high = table.fences([10, 11, 12, 11, 10, 40])
    assert low < 10 and 12 < high < 40


def test_too_few_episodes_or_another_scenario_flag_nothing():
    assert not any(r.flags for r in table.outliers(rows_of([10, 11, 40], [0, 0, 9])))
    mixed = rows_of([10, 11, 12], [0, 0, 0]) + rows_of([90], [0], scenario="complex")
    assert not any(r.flags for r in table.outliers(mixed))  # 90 is long only against others


def test_sorting_by_any_column_with_missing_values_last():
    rows = [dataclasses.replace(r, disagree=d) for r, d in
            zip(rows_of([12, 10, 11], [0, 3, 1]), [0.5, None, 0.1])]
    assert [r.length for r in table.sort_rows(rows, "length")] == [10, 11, 12]
    assert [r.stalls for r in table.sort_rows(rows, "stalls", descending=True)] == [3, 1, 0]
    assert [r.disagree for r in table.sort_rows(rows, "disagree")] == [0.1, 0.5, None]
    assert [r.disagree for r in table.sort_rows(rows, "disagree", True)] == [0.5, 0.1, None]
    assert {c.field for c in table.COLUMNS} == set(table.SORT_KEYS)
    with pytest.raises(ValueError, match="unknown sort key"):
        table.sort_rows(rows, "colour")


def test_the_html_table_escapes_and_shades_outliers():
    rows = table.outliers(rows_of([10, 11, 12, 11, 10, 40], [0] * 6))
    rows[0] = dataclasses.replace(rows[0], source="<script>")
    page = table.table_html(rows, "length", descending=True)
    assert "<script>" not in page and "&lt;script&gt;" in page
    assert page.count(table.FLAGGED_STYLE) == 1 and "length ▼" in page
    assert [c.title for c in table.COLUMNS][4:11] == [
        "length", "outcome", "collisions", "avoidable", "stall ticks", "direction changes",
        "disagreement"]


def test_disagreement_is_measured_against_the_current_model(state):
    first = state.episode_rows()  # measured on a thread of its own: pending at first
    assert all(r.pending and r.disagree is None for r in first)
    assert table.cell(first[0], "disagree") == table.PENDING
    version = state.version
    assert state.figures.wait()
    wait_for(lambda: state.version > version)  # the pages are told to redraw
    rows = state.episode_rows()
    assert [r.disagree for r in rows] == [0.0, 0.0]  # the fake N=5 remembers what it saw
    assert not any(r.pending for r in rows) and table.cell(rows[0], "disagree") == "0%"
    odd = human(state.scenario(SCENARIO), ("stop", "stop", "up"))
    assert table.disagreement(None, odd) is None
    model = state.policy(SCENARIO, state.policy_keys()[1])  # N=5 as trained
    assert table.disagreement(model, odd) == pytest.approx(
        sum(model.act(w) != c for w, c in zip(odd.worlds(), odd.commands)) / 3)
    assert state.episode_rows() == rows  # cached, same figures


def test_a_new_model_keeps_the_old_figure_until_measured_again():
    scenario = load_scenario(SCENARIO)
    demo = human(scenario, ("stop", "stop", "up"))

    class Always:
        def __init__(self, command):
            self.command = command

        def act(self, world):
            return self.command

    ready = []
    cache = table.FigureCache(on_ready=lambda: ready.append(1), refresh_seconds=0.0)
    model = Always("stop")
    assert cache.rows([("a.yaml", demo)], lambda _: model)[0].pending
    assert cache.wait() and ready
    row = cache.rows([("a.yaml", demo)], lambda _: model)[0]
    assert row.disagree == pytest.approx(1 / 3) and not row.pending
    newer = Always("up")
    row = cache.rows([("a.yaml", demo)], lambda _: newer)[0]
    assert row.pending and row.disagree == pytest.approx(1 / 3)  # the last figure, marked
    assert table.cell(row, "disagree") == "33% …"
    wait_for(lambda: not cache.rows([("a.yaml", demo)], lambda _: newer)[0].pending)
    assert cache.rows([("a.yaml", demo)], lambda _: newer)[0].disagree == pytest.approx(2 / 3)
    assert cache.rows([("a.yaml", demo)], lambda _: None)[0].disagree is None  # no model
    cache.stop()


def test_trimmed_keeps_the_replay_and_trains_only_the_ticks_kept():
    scenario = load_scenario(SCENARIO)
    expert = Demonstrator().demonstrate(scenario, seed=0)
    cut = trimmed(expert, 2, 6)
    assert cut.commands == expert.commands[:6] and cut.instances_from == 2
    assert cut.teacher_ticks == 4 and cut.label is None and cut.start == expert.start
    assert demos_io.loads(demos_io.dumps(dataclasses.replace(cut, created="2026-01-01T00:00:00+00:00"))) == dataclasses.replace(
        cut, created="2026-01-01T00:00:00+00:00")
    for first, last in ((3, 3), (-1, 4), (0, len(expert) + 1), (0, len(expert))):
        with pytest.raises(ValueError):
            trimmed(expert, first, last)
    correction = dataclasses.replace(expert, source="correction", instances_from=2, handback=5,
                                     takeover_reason="chosen")
    assert len(expert) == 7
    assert trimmed(correction, 1, 4).instances_from == 2  # the take-over tick stays
    assert trimmed(correction, 1, 6).handback == 5
    assert trimmed(correction, 1, 4).handback is None  # cut before the hand-back
    with pytest.raises(ValueError, match="hand-back"):
        trimmed(correction, 5, 7)


def test_trim_saves_a_new_file_and_keeps_the_original(state):
    entry = state.entries(SCENARIO)[0]
    before = state.read(entry.name)
    new = state.trim(entry.name, 1, 5)
    assert new.name != entry.name and state.read(entry.name) == before
    loaded = demos_io.load_demonstration(state.demos_dir / new.name)
    assert loaded.commands == entry.demo.commands[:5] and loaded.instances_from == 1
    assert table.cell(table.row_of(new.name, loaded), "length") == "5 (trains 1..5)"
    assert len(state.entries()) == 3
    with pytest.raises(AppError, match="trim ticks 0..*nothing to trim"):
        state.trim(entry.name, 0, len(entry.demo.commands))
    wait_for(state.trainer.idle)
    assert all(s.saved == 3 and s.behind == 0 for s in state.trainer.status(SCENARIO))


def test_a_label_is_stored_in_the_file_and_survives_a_restart(state):
    entry = state.entries(SCENARIO)[0]
    state.set_label(entry.name, "bad")
    assert demos_io.load_demonstration(state.demos_dir / entry.name).label == "bad"
    assert {e.name: e.demo.label for e in AppState(state.data_dir).entries()}[entry.name] == "bad"
    assert [r.label for r in state.episode_rows()] == ["bad", None]
    state.set_label(entry.name, None)
    assert demos_io.load_demonstration(state.demos_dir / entry.name).label is None
    with pytest.raises(AppError, match="label: expected one of good, bad, review"):
        state.set_label(entry.name, "great")
    assert state.duplicate_of(entry.demo) is not None  # the label aside, the same record


def test_a_version_1_file_without_a_label_still_loads(tmp_path):
    scenario = load_scenario(SCENARIO)
    data = demos_io.demonstration_to_dict(Demonstrator().demonstrate(scenario, seed=0))
    v1 = {k: v for k, v in data.items() if k in demos_io.FIELDS_V1}
    v1["version"] = 1
    import json
    demo = demos_io.loads(json.dumps(v1))
    assert demo.label is None and table.row_of("v1.json", demo).label is None
