"""Fuzzing the file loaders (tests/fuzzing.py): a few hundred seeded malformed files per loader.

Each must give a one-line user error naming the file, or load a valid object, within
``fuzzing.CASE_SECONDS`` of CPU time and ``fuzzing.CASE_BYTES`` of memory growth. A failure
names its case; ``python scripts/fuzz.py --loader L --seed 0 --case N --show`` replays it.
``scripts/fuzz.py --count 2000`` runs the long version.
"""

from __future__ import annotations

import pytest

import fuzzing
from learch.core.errors import UserError

COUNT = 320
"""Files per loader."""
SEED = 0


@pytest.mark.parametrize("loader", sorted(fuzzing.LOADERS))
def test_malformed_files_give_one_line_errors_or_valid_objects(loader, tmp_path):
    failures = []
    kinds = set()

    def note(index, names, result):
        kinds.update(names)
        if result.outcome not in ("one-line error", "loaded anyway"):
            failures.append(f"case {index} ({'+'.join(names)}): {result.outcome}: {result.detail}")

    counts = fuzzing.run(loader, COUNT, SEED, folder=tmp_path, on_result=note)
    assert not failures, f"{len(failures)} of {COUNT} {loader} files:\n" + "\n".join(failures[:20])
    assert sum(counts.values()) == COUNT and counts["one-line error"] > COUNT // 2
    # every kind of mutation was tried (and the loader's own, for model files the absurd ones)
    assert kinds == set(fuzzing.MUTATIONS) | set(fuzzing.LOADERS[loader].extra)


def test_cases_are_reproducible_from_their_seed(tmp_path):
    seeds = fuzzing.LOADERS["scenario"].seeds(tmp_path)
    assert fuzzing.case(seeds, 3, "scenario", 11) == fuzzing.case(seeds, 3, "scenario", 11)
    assert fuzzing.case(seeds, 3, "scenario", 11) != fuzzing.case(seeds, 4, "scenario", 11)


def _loader(load) -> fuzzing.Loader:
    return fuzzing.Loader("probe", lambda folder: [b"x"], load, lambda obj: obj == "ok")


def _raise(error: Exception):
    def load(data, name):
        raise error
    return load


def test_the_harness_tells_each_outcome_apart(monkeypatch):
    run = fuzzing.run_one
    assert run(_loader(lambda data, name: "ok"), b"", "f").outcome == "loaded anyway"
    assert run(_loader(lambda data, name: "odd"), b"", "f").outcome == "traceback"
    assert run(_loader(_raise(UserError("f: bad"))), b"", "f").outcome == "one-line error"
    assert run(_loader(_raise(UserError("f: a\nb"))), b"", "f").outcome == "bad message"
    assert run(_loader(_raise(UserError("other: x"))), b"", "f").outcome == "bad message"
    assert run(_loader(_raise(KeyError("missing"))), b"", "f").outcome == "traceback"
    monkeypatch.setattr(fuzzing, "CASE_BYTES", 10 * 2**20)
    assert run(_loader(lambda d, n: len(bytearray(20 * 2**20)) and "ok"), b"", "f").outcome \
        == "hang/runaway"
    monkeypatch.setattr(fuzzing, "CASE_SECONDS", 0.0)
    assert run(_loader(lambda d, n: sum(range(10**6)) and "ok"), b"", "f").outcome == "hang/runaway"
