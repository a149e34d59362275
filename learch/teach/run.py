"""A teaching run: every (protocol, learner, seed) session, in this process, in local processes
or on a Dask cluster (:mod:`learch.parallel`), results in key order whatever the finishing
order.

What travels to a worker is plain data (:func:`job_data`): every scenario as its YAML text and
source, the held-out tests as texts and starts, the teacher's label and the settings. A session
is a function of that data and its key, so every executor gives the same rows.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable, Sequence

from learch.core.scenario import Scenario, parse_scenario
from learch.teach.corrections import CorrectionSettings
from learch.teach.loop import TeachSettings, TestSet, run_session
from learch.teach.teacher import TeacherSpec


def scenario_data(scenario: Scenario, text: str | None = None) -> dict:
    """A scenario as plain data: its text (read from its source file if not given)."""
    if text is None:
        text = Path(scenario.source).read_text(encoding="utf-8")
    return {"text": text, "source": str(scenario.source), "name": scenario.name}


def load_data(data: dict) -> Scenario:
    return parse_scenario(data["text"], source=data["source"], default_name=data["name"])


def job_data(scenarios: Sequence[dict], tests: Sequence[tuple[str, dict, Sequence]],
             teacher: TeacherSpec, settings: TeachSettings) -> dict:
    """The plain data of a run: ``scenarios`` and the tests' scenarios from
    :func:`scenario_data`, tests as ``(label, scenario data, starts)``."""
    plain = dataclasses.asdict(settings)
    return {"scenarios": list(scenarios),
            "tests": [{"label": label, "scenario": data, "starts": [list(s) for s in starts]}
                      for label, data, starts in tests],
            "teacher": {"style": teacher.style, "noise": teacher.noise},
            "settings": plain}


def session_task(job: dict, key: tuple) -> dict:
    """One session of a run (``key``: protocol, learner, seed), as plain rows."""
    protocol, learner, seed = key
    scenarios = [load_data(d) for d in job["scenarios"]]
    tests = [TestSet(t["label"], load_data(t["scenario"]), tuple(tuple(s) for s in t["starts"]))
             for t in job["tests"]]
    plain = dict(job["settings"])
    plain["corrections"] = CorrectionSettings(**plain["corrections"])
    result = run_session(scenarios, tests, TeacherSpec(**job["teacher"]), protocol, learner,
                         int(seed), TeachSettings(**plain))
    return {"rows": result.rows, "corrections": result.corrections, "help": result.help}


def run_teach(job: dict, keys: Sequence[tuple], *, jobs: int | None = None,
              cluster: str | None = None,
              done: Callable[[tuple], None] | None = None) -> dict[tuple, dict]:
    """Every session of ``keys``; results by key, in the order of ``keys``."""
    from learch.parallel import run_tasks

    return run_tasks(session_task, job, keys, jobs=jobs, cluster=cluster, done=done)


__all__ = ["job_data", "load_data", "run_teach", "scenario_data", "session_task"]
