"""Model files: a trained model as JSON (DESIGN §3, last bullet).

A model is data (:mod:`learch.learn.model`): the learner's parameters and its
:class:`~learch.learn.model.FittedState`: feature-set name, step count, loss, and every round's stump
table (feature index, threshold, outputs left and right, weight / sum of weights, and the
round's step size). Floats are written with ``repr`` precision, so a loaded model's costs are
bit-for-bit those of the saved one. The iteration history is kept too, without its wall-clock
``seconds`` (so equal training gives equal files; a loaded record has ``seconds = NaN``).
Writes are atomic (temporary file in the same folder, then ``os.replace``). Nothing here uses
pickle.

Every problem with a file raises :class:`ModelError` with one line naming the file and field.
This module knows the model's data types only (:mod:`learch.learn.model`), not the learner:
:meth:`learch.learn.learner.Learch.save` and ``load`` call :func:`write_model` and
:func:`read_model`.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from learch.core.errors import UserError
from learch.core.fields import FieldReader
from learch.core.fileio import write_atomic
from learch.learn.features import FEATURE_SETS
from learch.core.errors import short
from learch.core.parsing import Malformed, parse_json, read_limited
from learch.learn.model import LOSSES, RECORD_FIELDS, FittedState, IterationRecord, LogCostmap, Round

OPTIONAL_PARAMS = ("cost", "safety", "train_safety")
"""Parameters added after model files of this version were first written: a file without them
gets the learner's defaults (``indexed``, ``off``, ``off``)."""
MAX_MODEL_BYTES = 50_000_000
"""Model files larger than this are refused before they are parsed (a 30-iteration N=5 model
of the bundled worlds is about 10-100 kB)."""
FORMAT = "learch-nav/learch-model"
VERSION = 2
"""2: finished steps carry one constant feature vector (``learch.learn.features``); a version-1
model scored them by their perception, so it would act differently: it is refused."""

_HISTORY_FIELDS = {name: kind for name, kind in RECORD_FIELDS.items() if name != "seconds"}
"""The history fields a file holds: every :class:`IterationRecord` field but wall-clock ``seconds``."""
_STUMP_FIELDS = ("feature", "threshold", "left", "right", "weight")


class ModelError(UserError):
    """A model file that cannot be used (or a model that does not fit a scenario); one line."""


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


class _Reader(FieldReader):
    error = ModelError

    def __init__(self, path: Path, param_names: Iterable[str]):
        super().__init__(str(path))
        self.path = path
        self.param_names = frozenset(param_names)

    def get(self, mapping: dict, key: str, field: str | None = None) -> Any:
        field = field or key
        if key not in mapping:
            raise self.fail(field, "missing")
        return mapping[key]

    def numbers(self, value: Any, field: str, count: int | None) -> np.ndarray:
        if not isinstance(value, list):
            raise self.fail(field, f"expected a list of numbers, got {type(value).__name__}")
        if count is not None and len(value) != count:
            raise self.fail(field, f"expected {count} numbers, got {len(value)}")
        return np.asarray([self.number(v, f"{field}[{i}]") for i, v in enumerate(value)],
                          dtype=np.float64)

    def read(self) -> ModelData:
        path = self.path
        if not path.exists():
            raise ModelError(f"{path}: no such model file")
        raw = read_limited(path, ModelError, max_bytes=MAX_MODEL_BYTES)
        try:
            doc = parse_json(raw.decode("utf-8"))
        except UnicodeDecodeError:
            raise ModelError(f"{path}: not a learch-nav model file (not UTF-8 text)") from None
        except Malformed as error:
            raise ModelError(
                f"{path}: corrupt or truncated model file (invalid JSON{error.at}: {error.problem})"
            ) from None
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
            raise self.fail("format", f"not a learch-nav model file (expected {FORMAT!r}, "
                                      f"found {short(found)})")
        version = doc.get("version")
        if version == 1:
            raise self.fail("version", "model version 1 predates the constant features of finished "
                                       f"steps (this learch-nav reads {VERSION}): retrain it")
        if version != VERSION:
            raise self.fail("version", f"unsupported model version {version!r} (this learch-nav reads {VERSION})")
        return self.validate(doc)

    def validate(self, doc: dict) -> ModelData:
        n_steps = self.integer(self.get(doc, "n_steps"), "n_steps", minimum=1, maximum=5)
        feature_set = self.get(doc, "feature_set")
        if not isinstance(feature_set, str) or feature_set not in FEATURE_SETS:
            raise self.fail("feature_set", f"unknown feature set {short(feature_set)}")
        step_dim = self.integer(self.get(doc, "step_dim"), "step_dim", minimum=1)
        loss = self.get(doc, "loss")
        if loss not in LOSSES:
            raise self.fail("loss", f"unknown loss {loss!r}")
        params = self.get(doc, "params")
        if not isinstance(params, dict):
            raise self.fail("params", "expected a mapping")
        for key in params:
            if key not in self.param_names:
                raise self.fail(f"params.{key}", "unknown parameter")
        missing = [name for name in self.param_names if name not in params and name not in OPTIONAL_PARAMS]
        if missing:
            raise self.fail(f"params.{missing[0]}", "missing (a model file names every parameter "
                                                    "of the learner that trained it)")
        if params.get("n_steps", n_steps) != n_steps:
            raise self.fail("params.n_steps", f"{params.get('n_steps')!r} disagrees with n_steps={n_steps}")
        if params.get("loss", loss) != loss:
            raise self.fail("params.loss", f"{params.get('loss')!r} disagrees with loss={loss!r}")
        refine_active = self.get(doc, "refine_active")
        if not isinstance(refine_active, bool):
            raise self.fail("refine_active", f"expected true or false, got {refine_active!r}")
        n_instances = self.integer(self.get(doc, "n_instances"), "n_instances", minimum=0)
        rounds_raw = self.get(doc, "rounds")
        if not isinstance(rounds_raw, list):
            raise self.fail("rounds", "expected a list")
        rounds = [self.round(r, f"rounds[{i}]", n_steps * step_dim) for i, r in enumerate(rounds_raw)]
        history_raw = self.get(doc, "history")
        if not isinstance(history_raw, list):
            raise self.fail("history", "expected a list")
        history = [self.record(r, f"history[{i}]") for i, r in enumerate(history_raw)]
        if sum(r["updated"] for r in history) != len(rounds):
            raise self.fail("history", f"{sum(r['updated'] for r in history)} updated iterations "
                                       f"but {len(rounds)} rounds")
        state = FittedState(
            feature_set=feature_set, log_costmap=LogCostmap(n_steps, step_dim, tuple(rounds)),
            history=tuple(IterationRecord.from_dict(r) for r in history),
            refine_active=refine_active, n_instances=n_instances)
        return ModelData(params=params, state=state)

    def round(self, raw: Any, field: str, n_features: int) -> Round:
        if not isinstance(raw, dict):
            raise self.fail(field, "expected a mapping")
        eta = self.number(self.get(raw, "eta", f"{field}.eta"), f"{field}.eta")
        feature_raw = self.get(raw, "feature", f"{field}.feature")
        if not isinstance(feature_raw, list) or not feature_raw:
            raise self.fail(f"{field}.feature", "expected a non-empty list of feature indices")
        features = [self.integer(v, f"{field}.feature[{i}]", minimum=0) for i, v in enumerate(feature_raw)]
        for i, v in enumerate(features):
            if v >= n_features:
                raise self.fail(f"{field}.feature[{i}]", f"index {v} out of range (n_steps * step_dim = {n_features})")
        count = len(features)
        arrays = {name: self.numbers(self.get(raw, name, f"{field}.{name}"), f"{field}.{name}", count)
                  for name in _STUMP_FIELDS[1:]}
        for name in ("left", "right"):
            bad = np.flatnonzero(np.abs(arrays[name]) != 1.0)
            if len(bad):
                raise self.fail(f"{field}.{name}[{bad[0]}]", f"stump outputs are -1 or +1, got {arrays[name][bad[0]]!r}")
        return Round(eta=eta, feature=np.asarray(features, dtype=np.int64), **arrays)

    def record(self, raw: Any, field: str) -> dict:
        if not isinstance(raw, dict):
            raise self.fail(field, "expected a mapping")
        record: dict[str, Any] = {}
        for name, kind in _HISTORY_FIELDS.items():
            value = self.get(raw, name, f"{field}.{name}")
            if kind is bool:
                if not isinstance(value, bool):
                    raise self.fail(f"{field}.{name}", f"expected true or false, got {value!r}")
            elif kind is int:
                value = self.integer(value, f"{field}.{name}", minimum=0)
            else:
                value = self.number(value, f"{field}.{name}", allow_none=name == "classifier_error")
            record[name] = value
        return record


def read_model(path: str | Path, param_names: Iterable[str]) -> ModelData:
    """The validated contents of a model file (``param_names``: the learner's parameters, any
    other is refused); :class:`ModelError` for any problem."""
    return _Reader(Path(path), param_names).read()
