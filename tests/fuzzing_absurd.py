"""Absurd model files for the fuzzing of tests/fuzzing.py: sizes and values beyond every limit
of a model file (learch.core.limits, "Model files"): empty rounds by the million, arrays of
zeros, rounds of 300,000 stumps, 1e308 weights, costs that would overflow, 5 MB values."""

from __future__ import annotations

import json
import math
import random
from typing import Any, Callable

from fuzzing_mutations import _set

_LONG = "v" * 5_000_000
"""A 5 MB value: a message quoting it whole would be 5 MB long."""


def _placeholder(doc: dict, path: tuple, raw: str) -> bytes:
    """``doc`` as JSON with the value at ``path`` replaced by the raw text ``raw``."""
    _set(doc, path, "@@raw@@")
    return json.dumps(doc).replace('"@@raw@@"', raw).encode()


def _empty_rounds(doc: dict, count: int) -> bytes:
    return _placeholder(doc, ("rounds",), "[" + "{}," * (count - 1) + "{}]")


def _zeros(doc: dict, count: int) -> bytes:
    return _placeholder(doc, ("rounds", 0, "threshold"), "[" + "0," * (count - 1) + "0]")


def _wide_round(doc: dict, count: int) -> dict:
    """Round 0 with ``count`` consistent stumps (weights summing to 1 per step)."""
    shares = doc["n_steps"] if doc["params"].get("cost") == "shared" else 1
    doc["rounds"][0] = {"eta": doc["rounds"][0]["eta"], "feature": [0] * count,
                        "threshold": [0.5] * count, "left": [1.0] * count,
                        "right": [-1.0] * count, "weight": [shares / count] * count}
    return doc


def _many_rounds(doc: dict, count: int) -> dict:
    doc["rounds"] = [doc["rounds"][0]] * count
    record = dict(doc["history"][0], updated=True)
    doc["history"] = [dict(record, iteration=i + 1) for i in range(count)]
    return doc


def _long_history(doc: dict, count: int) -> dict:
    record = dict(doc["history"][0], updated=False)
    doc["history"] = doc["history"] + [dict(record, iteration=len(doc["history"]) + i + 1)
                                       for i in range(count)]
    return doc


def _overflowing(doc: dict) -> dict:
    """Rounds each fine alone whose stumps all push one way: S reaches 100 * 8 = 800."""
    doc["params"].update(step_size=100.0, cost="indexed")
    doc = _wide_round(doc, 1)
    doc["rounds"][0]["eta"] = 100.0
    return _many_rounds(doc, 8)


def _set_value(path: tuple, value: Any) -> Callable[[dict], dict]:
    def edit(doc: dict) -> dict:
        _set(doc, path, value)
        return doc
    return edit


def _all(key: str, value: float) -> Callable[[dict], dict]:
    def edit(doc: dict) -> dict:
        doc["rounds"][0][key] = [value] * len(doc["rounds"][0][key])
        return doc
    return edit


ABSURD_LEARCH: list[tuple[str, Callable[[dict], Any], str]] = [
    # (name, edit of a good document -> document or bytes, the field the refusal names)
    ("30 MB of empty rounds", lambda d: _empty_rounds(d, 10_000_000), "too large"),
    ("49 MB of empty rounds", lambda d: _empty_rounds(d, 16_000_000), "too large"),
    ("30 MB array of zeros", lambda d: _zeros(d, 15_000_000), "too large"),
    ("1.3 M zeros", lambda d: _zeros(d, 1_300_000), "too large"),
    ("10,001 empty rounds", lambda d: _empty_rounds(d, 10_001), "rounds"),
    ("a round of 300,000 stumps", lambda d: _wide_round(d, 300_000), "too large"),
    ("a round of 50,000 stumps", lambda d: _wide_round(d, 50_000), "rounds[0].feature"),
    ("a round of n_stumps * N + 1 stumps", lambda d: _wide_round(d, 31), "rounds[0].feature"),
    ("10,001 rounds", lambda d: _many_rounds(_wide_round(d, 1), 10_001), "rounds: 10,001 rounds"),
    ("102,000 stumps in all", lambda d: _many_rounds(d, 3_400), "rounds: 102,000 stumps"),
    ("10,001 iterations", lambda d: _long_history(d, 10_001), "history"),
    ("costs that overflow", _overflowing, "rounds: the log-cost S"),
    ("weights of 1e308", _set_value(("rounds", 0, "weight", 0), 1e308), "rounds[0].weight[0]"),
    ("weights of -1e308", _set_value(("rounds", 0, "weight", 1), -1e308), "rounds[0].weight[1]"),
    ("weights all 0", _all("weight", 0.0), "rounds[0].weight"),
    ("weights all 1e-308", _all("weight", 1e-308), "rounds[0].weight"),
    ("eta -1e308", _set_value(("rounds", 0, "eta"), -1e308), "rounds[0].eta"),
    ("eta 1e308", _set_value(("rounds", 1, "eta"), 1e308), "rounds[1].eta"),
    ("threshold 1e308", _set_value(("rounds", 0, "threshold", 0), 1e308), "rounds[0].threshold[0]"),
    ("threshold NaN", _set_value(("rounds", 0, "threshold", 0), math.nan), "rounds[0].threshold[0]"),
    ("n_iter 1e12", _set_value(("params", "n_iter"), 10**12), "params.n_iter"),
    ("step_size 1e308", _set_value(("params", "step_size"), 1e308), "params.step_size"),
    ("n_stumps 300,000", _set_value(("params", "n_stumps"), 300_000), "params.n_stumps"),
    ("step_dim 1e12", _set_value(("step_dim",), 10**12), "step_dim"),
    ("n_instances 1e29", _set_value(("n_instances",), 10**29), "n_instances"),
    ("history eta 1e308", _set_value(("history", 0, "eta"), 1e308), "history[0].eta"),
    ("classifier error 7", _set_value(("history", 0, "classifier_error"), 7.0),
     "history[0].classifier_error"),
    ("iteration 0", _set_value(("history", 0, "iteration"), 0), "history[0].iteration"),
    ("a 5 MB version", _set_value(("version",), _LONG), "version"),
    ("a 5 MB feature set", _set_value(("feature_set",), _LONG), "feature_set"),
    ("a 5 MB loss", _set_value(("loss",), _LONG), "loss"),
    ("a 5 MB parameter value", _set_value(("params", "safety"), _LONG), "params.safety"),
    ("a 5 MB unknown key", _set_value((_LONG,), 1), "unknown key"),
]
"""Absurd LEARCH model files: each must be refused with one short line naming the field."""

ABSURD_BASELINE: list[tuple[str, Callable[[dict], Any], str]] = [
    ("C -1", _set_value(("C",), -1), "C"),
    ("C not a number", _set_value(("C",), "strong"), "C"),
    ("n_examples -1", _set_value(("n_examples",), -1), "n_examples"),
    ("n_examples not a number", _set_value(("n_examples",), "many"), "n_examples"),
    ("training_agreement 7.0", _set_value(("training_agreement",), 7.0), "training_agreement"),
    ("training_agreement not a number", _set_value(("training_agreement",), "high"),
     "training_agreement"),
    ("coefficient 1e308", _set_value(("coef", 0), 1e308), "coef[0]"),
    ("mean 1e308", _set_value(("mean", 1), 1e308), "mean[1]"),
    ("scale 1e-308", _set_value(("scale", 2), 1e-308), "scale[2]"),
    ("intercept 1e308", _set_value(("intercept",), 1e308), "intercept"),
    ("100,000 coefficients", lambda d: dict(d, mean=[0.0] * 100_000, scale=[1.0] * 100_000,
                                            coef=[0.0] * 100_000), "mean"),
    ("a 5 MB version", _set_value(("version",), _LONG), "version"),
    ("a 5 MB random_state", _set_value(("random_state",), _LONG), "random_state"),
    ("a 5 MB unknown key", _set_value((_LONG,), 1), "unknown key"),
]
"""Absurd behaviour-cloning files, as :data:`ABSURD_LEARCH`."""


def absurd_model(seeds: list[bytes], name: str) -> tuple[bytes, str]:
    """The absurd model file ``name`` of :data:`ABSURD_LEARCH` or :data:`ABSURD_BASELINE`
    (made from a good seed of the right kind, N = 3 step-shared for LEARCH) and its field."""
    for table, seed in ((ABSURD_LEARCH, seeds[1]), (ABSURD_BASELINE, seeds[2])):
        for case_name, edit, field in table:
            if case_name == name:
                made = edit(json.loads(seed))
                return (made if isinstance(made, bytes) else json.dumps(made).encode()), field
    raise KeyError(name)


def _absurd(rng: random.Random, data: bytes) -> bytes:
    """One absurd size or value of a model file (the model loader only); the seed is kept
    when it is no model file."""
    text = data.decode("utf-8")
    doc = json.loads(text)
    table = ABSURD_BASELINE if "coef" in doc else ABSURD_LEARCH
    if "rounds" in doc and len(doc["rounds"]) < 2:
        return data
    name, edit, _ = rng.choice(table)
    made = edit(doc)
    return made if isinstance(made, bytes) else json.dumps(made).encode()
