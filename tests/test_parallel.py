"""The shared runner (learch.parallel): results by key in the order of the keys whatever order
tasks finish in, tasks added as others finish and run before those waiting, version checks."""

from __future__ import annotations

import sys
import time

import pytest

from learch.core.errors import UserError
from learch.parallel import Runner, describe, environment, parse_cluster, run_tasks
from learch.parallel.runner import keyed


def square(job: dict, key: tuple) -> dict:
    """A task: the first key part squared plus the job's base; the first key sleeps a while
    when the job says so, to finish after the others."""
    if key[0] == 0:
        time.sleep(job.get("delay", 0))
    return {"value": job["base"] + key[0] ** 2, "name": key[1]}


KEYS = [(i, f"k{i}") for i in range(6)]


def test_serial_results_come_by_key_in_the_order_of_the_keys():
    finished = []
    results = run_tasks(square, {"base": 10}, KEYS, done=finished.append)
    assert list(results) == KEYS and finished == KEYS
    assert [r["value"] for r in results.values()] == [10 + i * i for i in range(6)]


def test_added_keys_run_before_the_waiting_ones():
    finished = []

    def then(key, results):
        assert key in results
        return [(10, "added"), (11, "added")] if key == (1, "k1") else []

    results = run_tasks(square, {"base": 0}, KEYS[:4], done=finished.append, then=then)
    assert finished == [KEYS[0], KEYS[1], (10, "added"), (11, "added"), KEYS[2], KEYS[3]]
    assert list(results) == KEYS[:4] + [(10, "added"), (11, "added")]
    assert results[(11, "added")]["value"] == 121


@pytest.mark.slow
def test_local_processes_give_the_serial_results_whatever_order_they_finish_in():
    job = {"base": 1, "delay": 1.0}  # key 0 finishes after the others
    finished = []
    added = {(1, "k1"): [(7, "added")]}
    with Runner(jobs=2) as runner:
        results = runner.run(square, job, KEYS, done=finished.append,
                             then=lambda key, _: added.get(key, []))
        again = runner.run(square, job | {"delay": 0}, KEYS)  # the same processes, a new batch
    assert sorted(finished) == sorted(KEYS + [(7, "added")])
    assert list(results) == KEYS + [(7, "added")]
    serial = run_tasks(square, job | {"delay": 0}, KEYS + [(7, "added")])
    assert results == serial
    assert again == {key: serial[key] for key in KEYS}


def test_keys_must_be_distinct_and_added_keys_new():
    with pytest.raises(ValueError, match="distinct"):
        run_tasks(square, {"base": 0}, [KEYS[0], KEYS[0]])
    with pytest.raises(ValueError, match="was given already"):
        run_tasks(square, {"base": 0}, KEYS[:2], then=lambda key, _: [KEYS[1]])


def test_a_worker_refuses_other_library_versions():
    expected = environment() | {"numpy": "0.0"}
    with pytest.raises(UserError, match=r"this worker runs numpy .* \(the run's: 0\.0\): "
                                        "install the same versions"):
        keyed(square, expected, {"base": 0}, KEYS[0])
    assert keyed(square, environment(), {"base": 0}, KEYS[2]) == (KEYS[2], square({"base": 0},
                                                                                 KEYS[2]))


def test_bad_jobs_and_clusters_are_one_line_errors():
    with pytest.raises(UserError, match="--jobs: must be at least 1, got 0"):
        Runner(jobs=0)
    for bad in ("local:0", "local:x", "local", " "):
        with pytest.raises(UserError, match="--cluster: expected"):
            parse_cluster(bad)
    assert parse_cluster("local:3") == ("local", 3)
    assert parse_cluster("tcp://host:8786") == ("address", "tcp://host:8786")
    with pytest.raises(ValueError, match="not both"):
        Runner(jobs=2, cluster="local:2")
    assert describe(None, None) == "this process"
    assert describe(3, None) == "3 local processes"
    assert describe(None, "local:2") == "a local Dask cluster of 2 worker processes"
    assert describe(None, "tcp://host:8786") == "the Dask cluster at tcp://host:8786"


@pytest.mark.parametrize("module, where, hint", [
    ("joblib", {"jobs": 2}, "--jobs needs joblib"),
    ("distributed", {"cluster": "local:1"}, "--cluster needs dask.distributed"),
])
def test_without_the_executor_the_error_says_how_to_install(monkeypatch, module, where, hint):
    monkeypatch.setitem(sys.modules, module, None)  # importing it fails
    with pytest.raises(UserError, match=hint) as caught:
        run_tasks(square, {"base": 0}, KEYS, **where)
    assert "pip install 'learch-nav[cluster]'" in str(caught.value)
    assert "\n" not in str(caught.value)


def test_a_runner_runs_only_inside_its_with_block():
    runner = Runner(jobs=2)
    with pytest.raises(RuntimeError, match="open the Runner first"):
        runner.run(square, {"base": 0}, KEYS)
    with runner:
        assert runner.run(square, {"base": 0}, KEYS[:1]) == {KEYS[0]: square({"base": 0},
                                                                              KEYS[0])}
    with pytest.raises(RuntimeError, match="open the Runner first"):
        runner.run(square, {"base": 0}, KEYS)
