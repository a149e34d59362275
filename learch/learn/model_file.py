"""Model files: a trained model as JSON (docs/design.md §3, last bullet).

A model is data (:mod:`learch.learn.model`): the learner's parameters and its
:class:`~learch.learn.model.FittedState`: feature-set name, step count, loss, and every round's stump
table (feature index, threshold, outputs left and right, weight / sum of weights, and the
round's step size). Floats are written with ``repr`` precision, so a loaded model's costs are
bit-for-bit those of the saved one. The iteration history is kept too, without its wall-clock
``seconds`` (so equal training gives equal files; a loaded record has ``seconds = NaN``).
Writes are atomic (temporary file in the same folder, then ``os.replace``). Nothing here uses
pickle.

Every problem with a file raises :class:`ModelError` with one line naming the file and field
(a value quoted in it is cut short). A file is read once (:func:`read_document`: at most
:data:`MAX_MODEL_BYTES` bytes and :data:`~learch.core.limits.MAX_MODEL_NODES` values, counted
before it is parsed) and checked against the limits of :mod:`learch.core.limits` before any
work that grows with them: rounds, stumps per round (at most ``n_stumps``, once per step for
the step-shared cost), stumps in all, history length; every number is finite, of its type and
in its range, and the log-cost ``S`` stays within ``+-MAX_LOG_COST`` for every feature vector
(:mod:`learch.learn.model_limits`), so the costs ``exp(S)`` cannot overflow.
This module knows the model's data types only (:mod:`learch.learn.model`), not the learner:
:meth:`learch.learn.learner.Learch.save` and ``load`` call :func:`write_model`,
:func:`read_document` and :func:`model_data` (with the learner's own check of a parameter).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from learch.core.errors import UserError, short
from learch.core.fields import FieldReader
from learch.core.fileio import write_atomic
from learch.core.limits import (MAX_COUNT, MAX_ITERATIONS, MAX_MODEL_NODES, MAX_STEP_DIM,
                                MAX_STEP_SIZE, MAX_STUMPS, MAX_THRESHOLD, MAX_TOTAL_STUMPS)
from learch.core.parsing import Malformed, json_items, parse_json, read_limited
from learch.learn.features import FEATURE_SETS
from learch.learn.model import LOSSES, RECORD_FIELDS, FittedState, IterationRecord, LogCostmap, Round
from learch.learn.model_limits import log_cost_problem, stumps_per_round

OPTIONAL_PARAMS = ("cost", "safety", "train_safety")
"""Parameters added after model files of this version were first written: a file without them
gets the learner's defaults (``indexed``, ``off``, ``off``)."""
MAX_MODEL_BYTES = 32_000_000
"""Model files larger than this are refused before they are parsed (a 30-iteration N=5 model
of the bundled worlds is about 10-100 kB; the largest within every limit of
:mod:`learch.core.limits` about 20 MB)."""
FORMAT = "learch-nav/learch-model"
VERSION = 2
"""2: finished steps carry one constant feature vector (``learch.learn.features``); a version-1
model scored them by their perception, so it would act differently: it is refused."""

_HISTORY_FIELDS = {name: kind for name, kind in RECORD_FIELDS.items() if name != "seconds"}
"""The history fields a file holds: every :class:`IterationRecord` field but wall-clock ``seconds``."""
_STUMP_FIELDS = ("feature", "threshold", "left", "right", "weight")
_ROUND_KEYS = ("eta",) + _STUMP_FIELDS
_KEYS = ("format", "version", "n_steps", "feature_set", "step_dim", "loss", "params",
         "refine_active", "n_instances", "rounds", "history")
_WEIGHT_SLACK = 1e-9
"""How far a round's weights may sum from 1 per step (files written before the weights lay on
the ``2**-52`` grid of :func:`learch.learn.model.exact_unit_weights` sum to 1 within rounding)."""


class ModelError(UserError):
    """A model file that cannot be used (or a model that does not fit a scenario); one line."""


def misfit(model, field: str, size: int, feature_set: str, scenario, gives: int) -> str:
    """The one line saying that ``model`` (named by its file, as loaded) does not fit
    ``scenario``: its ``field`` holds ``size`` features of ``feature_set``, the scenario gives
    ``gives``."""
    return (f"{model.__dict__.get('_source', 'model')}: {field}: {size} features per step "
            f"(feature set {feature_set!r}), but scenario {short(scenario.name)} gives {gives} "
            f"(its commands: {', '.join(scenario.commands)}): the model does not fit this "
            "scenario")


@dataclasses.dataclass(frozen=True, eq=False)
class ModelData:
    """The contents of a model file: the learner's parameters and its fitted state."""

    params: dict
    """Constructor parameters, in the file's order."""
    state: FittedState


def model_payload(params: Mapping[str, Any], state: FittedState) -> dict:
    """The JSON document of a fitted model: ``params`` (its learner's parameters, in order,
    with ``n_steps`` and ``loss``) and its ``state``."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "n_steps": int(params["n_steps"]),
        "feature_set": state.feature_set,
        "step_dim": int(state.step_dim),
        "loss": params["loss"],
        "params": {k: (int(v) if isinstance(v, np.integer) else v) for k, v in params.items()},
        "refine_active": bool(state.refine_active),
        "n_instances": int(state.n_instances),
        "rounds": [
            {
                "eta": float(r.eta),
                "feature": [int(v) for v in r.feature],
                "threshold": [float(v) for v in r.threshold],
                "left": [float(v) for v in r.left],
                "right": [float(v) for v in r.right],
                "weight": [float(v) for v in r.weight],
            }
            for r in state.rounds
        ],
        "history": [
            {name: value for name, value in record.to_dict().items() if name in _HISTORY_FIELDS}
            for record in state.history
        ],
    }


def write_model(path: str | Path, params: Mapping[str, Any], state: FittedState) -> Path:
    """Write a fitted model (its learner's ``params`` and ``state``) to ``path`` atomically;
    returns the path."""
    path = Path(path)
    text = json.dumps(model_payload(params, state), indent=1, allow_nan=False) + "\n"
    try:
        write_atomic(path, text)
    except OSError as error:
        raise ModelError(f"{path}: cannot write model file: {error.strerror or error}") from None
    return path


def read_document(path: str | Path, error: type[UserError] = ModelError) -> Any:
    """The parsed JSON of a model file (LEARCH or behaviour cloning), read once: at most
    :data:`MAX_MODEL_BYTES` bytes and ``MAX_MODEL_NODES`` values; ``error`` otherwise."""
    path = Path(path)
    raw = read_limited(path, error, max_bytes=MAX_MODEL_BYTES, what="model file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{path}: not a learch-nav model file (not UTF-8 text)") from None
    items = json_items(text)
    if items > MAX_MODEL_NODES:
        raise error(f"{path}: model file too large: {items:,} values, commas, colons and "
                    f"brackets, at most {MAX_MODEL_NODES:,}")
    try:
        return parse_json(text)
    except Malformed as problem:
        raise error(f"{path}: corrupt or truncated model file (invalid JSON{problem.at}: "
                    f"{problem.problem})") from None


def _key_field(field: str | None, key: Any) -> str:
    """``field.key`` for a message, the key cut short when long or odd (as the scenario loader)."""
    name = key if isinstance(key, str) and len(key) <= 40 and key.isprintable() else short(key, 40)
    return f"{field}.{name}" if field else name


ParamCheck = Callable[[str, Any], "str | None"]
"""A learner's check of one parameter: the problem with ``name=value``, or ``None``."""


class _Reader(FieldReader):
    error = ModelError

    def __init__(self, source: str, param_names: Iterable[str], check: ParamCheck | None):
        super().__init__(source)
        self.param_names = frozenset(param_names)
        self.check = check

    def get(self, mapping: dict, key: str, field: str | None = None) -> Any:
        field = field or key
        if key not in mapping:
            raise self.fail(field, "missing")
        return mapping[key]

    def keys(self, mapping: dict, known: Iterable[str], field: str | None) -> None:
        known = tuple(known)
        for key in mapping:
            if key not in known:
                raise self.fail(_key_field(field, key), f"unknown key (known: {', '.join(known)})")

    def list_of(self, value: Any, field: str, most: int, what: str) -> list:
        if not isinstance(value, list):
            raise self.fail(field, f"expected a list, got {type(value).__name__}")
        if len(value) > most:
            raise self.fail(field, f"{len(value):,} {what}, at most {most:,}")
        return value

    def numbers(self, value: Any, field: str, count: int, low: float, high: float,
                integer: bool = False, range_name: str | None = None) -> np.ndarray:
        """``count`` numbers in ``[low, high]`` (integers with ``integer``), as an array."""
        if not isinstance(value, list):
            raise self.fail(field, f"expected a list of numbers, got {type(value).__name__}")
        if len(value) != count:
            raise self.fail(field, f"expected {count:,} numbers, got {len(value):,}")
        kinds = (int,) if integer else (int, float)
        bad = next((i for i, v in enumerate(value) if type(v) not in kinds), None)
        if bad is not None:
            kind = "an integer" if integer else "a number"
            raise self.fail(f"{field}[{bad}]", f"expected {kind}, got {short(value[bad])}")
        array = np.asarray([max(min(v, 2**63 - 1), -2**63) for v in value] if integer else value,
                           dtype=np.int64 if integer else np.float64)
        outside = np.flatnonzero(~((array >= low) & (array <= high)))  # NaN is outside too
        if len(outside):
            i = int(outside[0])
            if range_name is not None:
                raise self.fail(f"{field}[{i}]", f"index {short(value[i])} out of range ({range_name})")
            raise self.fail(f"{field}[{i}]", f"{short(value[i])} is outside {low:g}..{high:g}")
        return array

    def bounded(self, value: Any, field: str, low: float, high: float,
                allow_none: bool = False) -> float:
        number = self.number(value, field, allow_none=allow_none)
        if not (low <= number <= high) and not (allow_none and value is None):
            raise self.fail(field, f"{short(value)} is outside {low:g}..{high:g}")
        return number

    def read(self, doc: Any) -> ModelData:
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
            raise self.fail("format", f"not a learch-nav model file (expected {FORMAT!r}, "
                                      f"found {short(found)})")
        version = doc.get("version")
        if version == 1:
            raise self.fail("version", "model version 1 predates the constant features of finished "
                                       f"steps (this learch-nav reads {VERSION}): retrain it")
        if version != VERSION or isinstance(version, bool):
            raise self.fail("version", f"unsupported model version {short(version)} "
                                       f"(this learch-nav reads {VERSION})")
        self.keys(doc, _KEYS, None)
        return self.validate(doc)

    def header(self, doc: dict) -> tuple[int, str, int, str]:
        n_steps = self.integer(self.get(doc, "n_steps"), "n_steps", minimum=1, maximum=5)
        feature_set = self.get(doc, "feature_set")
        if not isinstance(feature_set, str) or feature_set not in FEATURE_SETS:
            raise self.fail("feature_set", f"unknown feature set {short(feature_set)}")
        step_dim = self.integer(self.get(doc, "step_dim"), "step_dim", minimum=1,
                                maximum=MAX_STEP_DIM)
        loss = self.get(doc, "loss")
        if not isinstance(loss, str) or loss not in LOSSES:
            raise self.fail("loss", f"unknown loss {short(loss)}")
        return n_steps, feature_set, step_dim, loss

    def params(self, doc: dict, n_steps: int, loss: str) -> dict:
        params = self.get(doc, "params")
        if not isinstance(params, dict):
            raise self.fail("params", "expected a mapping")
        for key in params:
            if key not in self.param_names:
                raise self.fail(_key_field("params", key), "unknown parameter")
        missing = [name for name in sorted(self.param_names)
                   if name not in params and name not in OPTIONAL_PARAMS]
        if missing:
            raise self.fail(f"params.{missing[0]}", "missing (a model file names every parameter "
                                                    "of the learner that trained it)")
        for name, value in params.items():
            problem = None if self.check is None else self.check(name, value)
            if problem is not None:
                raise self.fail(f"params.{name}", problem)
        if params.get("n_steps", n_steps) != n_steps:
            raise self.fail("params.n_steps", f"{short(params.get('n_steps'))} disagrees with "
                                              f"n_steps={n_steps}")
        if params.get("loss", loss) != loss:
            raise self.fail("params.loss", f"{short(params.get('loss'))} disagrees with "
                                           f"loss={loss!r}")
        return params

    def validate(self, doc: dict) -> ModelData:
        n_steps, feature_set, step_dim, loss = self.header(doc)
        params = self.params(doc, n_steps, loss)
        refine_active = self.boolean(self.get(doc, "refine_active"), "refine_active")
        n_instances = self.integer(self.get(doc, "n_instances"), "n_instances", minimum=0,
                                   maximum=MAX_COUNT)
        rounds = self.rounds(self.get(doc, "rounds"), params, n_steps, step_dim)
        history_raw = self.list_of(self.get(doc, "history"), "history", MAX_ITERATIONS,
                                   "iterations")
        history = [self.record(r, f"history[{i}]", i + 1, params)
                   for i, r in enumerate(history_raw)]
        if sum(r["updated"] for r in history) != len(rounds):
            raise self.fail("history", f"{sum(r['updated'] for r in history)} updated iterations "
                                       f"but {len(rounds)} rounds")
        state = FittedState(
            feature_set=feature_set, log_costmap=LogCostmap(n_steps, step_dim, tuple(rounds)),
            history=tuple(IterationRecord.from_dict(r) for r in history),
            refine_active=refine_active, n_instances=n_instances)
        return ModelData(params=params, state=state)

    def rounds(self, raw: Any, params: dict, n_steps: int, step_dim: int) -> list[Round]:
        raw = self.list_of(raw, "rounds", MAX_ITERATIONS, "rounds")
        n_stumps = params.get("n_stumps", MAX_STUMPS)
        per_round = stumps_per_round(n_stumps if isinstance(n_stumps, int) else MAX_STUMPS,
                                     n_steps, params.get("cost", "indexed"))
        total = 0
        for i, round_ in enumerate(raw):  # sizes first, before any work that grows with them
            stumps = round_.get("feature") if isinstance(round_, dict) else None
            count = len(stumps) if isinstance(stumps, list) else 0
            if count > per_round:
                raise self.fail(f"rounds[{i}].feature", f"{count:,} stumps, at most {per_round:,} "
                                f"(n_stumps = {n_stumps}{' per step' if per_round > n_stumps else ''})")
            total += count
        if total > MAX_TOTAL_STUMPS:
            raise self.fail("rounds", f"{total:,} stumps in all, at most {MAX_TOTAL_STUMPS:,}")
        step_size = params.get("step_size", MAX_STEP_SIZE)
        high = float(step_size) if isinstance(step_size, (int, float)) else MAX_STEP_SIZE
        shares = n_steps if params.get("cost") == "shared" else 1
        rounds = [self.round(r, f"rounds[{i}]", n_steps * step_dim, high, shares)
                  for i, r in enumerate(raw)]
        problem = log_cost_problem(rounds)
        if problem is not None:
            raise self.fail("rounds", problem)
        return rounds

    def round(self, raw: Any, field: str, n_features: int, max_eta: float, shares: int) -> Round:
        if not isinstance(raw, dict):
            raise self.fail(field, "expected a mapping")
        self.keys(raw, _ROUND_KEYS, field)
        eta = self.number(self.get(raw, "eta", f"{field}.eta"), f"{field}.eta")
        if not 0 < eta <= max_eta:
            raise self.fail(f"{field}.eta", f"{short(raw['eta'])} is outside (0, {max_eta:g}] "
                                            "(0 < eta <= params.step_size)")
        feature_raw = self.get(raw, "feature", f"{field}.feature")
        if not isinstance(feature_raw, list) or not feature_raw:
            raise self.fail(f"{field}.feature", "expected a non-empty list of feature indices")
        count = len(feature_raw)
        arrays = {"feature": self.numbers(feature_raw, f"{field}.feature", count, 0, n_features - 1,
                                          integer=True,
                                          range_name=f"n_steps * step_dim = {n_features}")}
        ranges = {"threshold": (-MAX_THRESHOLD, MAX_THRESHOLD), "left": (-1, 1), "right": (-1, 1),
                  "weight": (0, 1)}
        for name, (low, high) in ranges.items():
            arrays[name] = self.numbers(self.get(raw, name, f"{field}.{name}"), f"{field}.{name}",
                                        count, low, high)
        for name in ("left", "right"):
            bad = np.flatnonzero(np.abs(arrays[name]) != 1.0)
            if len(bad):
                raise self.fail(f"{field}.{name}[{bad[0]}]",
                                f"stump outputs are -1 or +1, got {short(arrays[name][bad[0]])}")
        total = math.fsum(arrays["weight"].tolist())
        if abs(total - shares) > _WEIGHT_SLACK * shares:
            raise self.fail(f"{field}.weight", f"the weights sum to {total!r}, not {shares} "
                                               f"({'1 per step' if shares > 1 else 'a round is an average'})")
        return Round(eta=eta, **arrays)

    def record(self, raw: Any, field: str, iteration: int, params: dict) -> dict:
        if not isinstance(raw, dict):
            raise self.fail(field, "expected a mapping")
        self.keys(raw, _HISTORY_FIELDS, field)
        record: dict[str, Any] = {}
        for name, kind in _HISTORY_FIELDS.items():
            value = self.get(raw, name, f"{field}.{name}")
            where = f"{field}.{name}"
            if kind is bool:
                value = self.boolean(value, where)
            elif kind is int:
                value = self.integer(value, where, minimum=0, maximum=MAX_COUNT)
            elif name == "eta":
                value = self.bounded(value, where, 0, MAX_STEP_SIZE)
            else:
                value = self.bounded(value, where, 0, 1, allow_none=name == "classifier_error")
            record[name] = value
        if record["iteration"] != iteration:
            raise self.fail(f"{field}.iteration", f"expected {iteration} (iterations count from "
                                                  f"1), got {record['iteration']}")
        for name in ("mismatches_with_loss", "mismatches_without_loss"):
            if record[name] > record["n_instances"]:
                raise self.fail(f"{field}.{name}", f"{record[name]} is more than n_instances = "
                                                   f"{record['n_instances']}")
        return record


def model_data(doc: Any, source: str, param_names: Iterable[str],
               check: ParamCheck | None = None) -> ModelData:
    """The validated contents of a parsed model file (``param_names``: the learner's
    parameters, any other is refused; ``check``: the learner's check of one parameter, run
    before the rounds are read); :class:`ModelError` for any problem."""
    return _Reader(str(source), param_names, check).read(doc)


def read_model(path: str | Path, param_names: Iterable[str],
               check: ParamCheck | None = None) -> ModelData:
    """:func:`model_data` of the file ``path`` (:func:`read_document`)."""
    return model_data(read_document(path), str(path), param_names, check)
